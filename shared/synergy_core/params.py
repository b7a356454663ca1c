"""Parameter models, one per job kind, with their bounds.

The same models validate the HTTP API, drive the worker and back the command line, so a
bound is written once. A *reference* field (``policy``, ``source``) names an input made by
an earlier step: a file path on the command line, an id in the job service.
Bounds are there so no request can ask for a year of compute.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal, Self

from pydantic import BaseModel, ConfigDict, Field, SerializationInfo, SerializerFunctionWrapHandler, field_validator, model_serializer, model_validator

from . import constants
from .budgets import TrainPresetName

if TYPE_CHECKING:
    from .cma_batch import Tolerances

# horizontal, sagittal: the training sets; frontal, upper: the paper's test sets (new
# targets); lower, tilted: ours, for validation, so that choosing among candidates never
# looks at a test set (spec §3).
TargetSetName = Literal["horizontal", "sagittal", "frontal", "upper", "lower", "tilted"]
ValidationSetName = Literal["lower", "tilted"]
ArmName = Literal["original", "shorter", "longer"]
ArmGeometry = Literal["authors", "simplified"]
Reference = Annotated[str, Field(min_length=1, max_length=512)]
Coordinate = Annotated[float, Field(ge=-2.0, le=2.0, allow_inf_nan=False)]

MAX_TRAIN_STEPS = 50_000_000
MAX_TARGETS = 64
MAX_GENERATIONS = 5000
MAX_REPEATS = 10
# The "converged" stopping rule and the neighbour warm start (bench/map_rules.py measures
# them against the paper's 500 generations on all four maps; docs/performance.md).
CONVERGED_TOLFUN = 1e-6
CONVERGED_TOLFUNHIST = 1e-6
CONVERGED_TOLX = 1e-5
NEIGHBOUR_SIGMA0 = 5e-3


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid")


# The bodies the package declares (synergy_core.bodies); a user's own is a BodyDeclaration.
BuiltinBodyName = Literal["authors", "authors_muscles", "pusher"]
ControlKind = Literal["signed", "excitation"]
MAX_MJCF_CHARS = 262_144
MAX_ACTUATORS = 64
MjcfName = Annotated[str, Field(min_length=1, max_length=128)]
# A body stored in the job service (POST /bodies), by id; the service puts its declaration
# in the job's params before a worker sees them.
StoredBodyId = Annotated[str, Field(pattern=r"^[0-9a-fA-F]{8}-?[0-9a-fA-F]{4}-?[0-9a-fA-F]{4}-?[0-9a-fA-F]{4}-?[0-9a-fA-F]{12}$")]


class BodyDeclaration(StrictModel):
    """A body of one's own: an MJCF model and the parts of it the method uses."""

    name: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
    mjcf: Annotated[str, Field(min_length=1, max_length=MAX_MJCF_CHARS)] = Field(description="MJCF text, self-contained: no <include> and no files (meshes, textures, height fields, skins).")
    effector: MjcfName = Field(description="The point that reaches the targets: a site's name, or a body's (its frame's origin).")
    actuators: Annotated[list[MjcfName], Field(min_length=1, max_length=MAX_ACTUATORS)] | None = Field(
        default=None, description="The actuators the policy drives, in this order; default: all of the model's. Others get 0."
    )
    joints: Annotated[list[MjcfName], Field(min_length=1, max_length=MAX_ACTUATORS)] | None = Field(
        default=None,
        description="The joints that belong to the body: the policy observes their positions and velocities; default: those the actuators drive. Other joints (an object's slides) are simulated but neither seen nor driven.",
    )
    home: Annotated[list[Annotated[float, Field(ge=-100.0, le=100.0, allow_inf_nan=False)]], Field(max_length=MAX_ACTUATORS)] | None = Field(
        default=None, description="The start pose: one position per body joint (rad or m); default: the model's qpos0."
    )
    control: ControlKind | None = Field(
        default=None,
        description="signed: torques in [-1, 1], NMF on their +/- split (the paper); excitation: muscle excitations in [0, 1], NMF on them directly. Default: excitation when every driven actuator is a muscle, else signed.",
    )


BodyChoice = BuiltinBodyName | BodyDeclaration | StoredBodyId


class _DefaultBodyUnwritten(StrictModel):
    """Params with a ``body`` field: the default body, named "authors" or not, is one body
    (its params compare alike), and it is left out of dumps, so every record made before
    bodies existed (policy configs, map fingerprints, summaries) reads, and hashes, as it did."""

    @field_validator("body", check_fields=False)
    @classmethod
    def _default_body_unnamed(cls, v: object) -> object:
        return None if v == "authors" else v

    @model_serializer(mode="wrap")
    def _without_default_body(self, handler: SerializerFunctionWrapHandler, info: SerializationInfo) -> dict[str, Any]:
        out: dict[str, Any] = handler(self)
        if out.get("body", "") is None:
            del out["body"]
        return out


class ArmParams(_DefaultBodyUnwritten):
    """Link lengths (m) of the arm; ``name`` picks a row of the paper's table 4. ``body``
    puts another body in its place (the lengths then apply to the authors' skeleton only)."""

    name: ArmName = "original"
    upper_arm_length: Annotated[float, Field(ge=0.15, le=0.6)] | None = None
    forearm_length: Annotated[float, Field(ge=0.1, le=0.5)] | None = None
    geometry: ArmGeometry = Field(
        default=constants.DEFAULT_ARM_GEOMETRY,
        description="authors: the authors' palm, four three-phalanx fingers and thumb (4.529 kg for the original arm); simplified: an earlier copy with two finger capsules and no thumb (4.463 kg).",
    )

    body: BodyChoice | None = Field(
        default=None,
        description="The body: authors (the default: the authors' 7-joint arm, torque-driven), authors_muscles (its skeleton and hand driven by an antagonist pair of muscles per joint: 14 excitations), pusher (gymnasium's 7-joint Pusher arm, its fingertip the effector), a declaration of one's own, or the id of one stored with POST /bodies.",
    )

    def lengths(self) -> tuple[float, float]:
        upper, fore = constants.ARM_LENGTHS[self.name]
        return (self.upper_arm_length or upper, self.forearm_length or fore)

    def sized_by_default(self) -> bool:
        """Whether the name and lengths are the original arm's (a body of its own ignores them)."""
        return self.name == "original" and self.upper_arm_length is None and self.forearm_length is None


class TaskParams(StrictModel):
    """Which targets to reach and which variant of the paper's reward to use."""

    target_set: TargetSetName = Field(
        default="horizontal",
        description="horizontal, sagittal: the paper's training planes; frontal, upper (5 cm above the horizontal circle): its test planes; lower (the horizontal circle 5 cm down) and tilted (the plane through x and (y+z)/sqrt 2, the authors' target mode 3): validation planes for choosing among candidates. 8 (or 32) targets at 15 cm around q_initial.",
    )
    n_directions: Literal[8, 32] = 8
    targets: Annotated[list[tuple[Coordinate, Coordinate, Coordinate]], Field(min_length=1, max_length=MAX_TARGETS)] | None = Field(
        default=None, description="User-given targets (m, world frame); overrides target_set."
    )
    velocity_term: Literal["joint", "hand"] = constants.DEFAULT_VELOCITY_TERM
    direction_convention: Literal["code", "paper"] = constants.DEFAULT_DIRECTION_CONVENTION
    hand_reading: Literal["after_step", "authors"] = constants.DEFAULT_HAND_READING


class TrainParams(StrictModel):
    """PPO training of one policy (paper §2.3)."""

    preset: TrainPresetName = Field(
        default="fast",
        description="fast: the recipe search's best, better than the paper's policies in 9-13 min alone on 2 cores (17 on a slower day); quick: about 1 cm in minutes; paper: the authors' recipe (hours); smoke: tests.",
    )
    arm: ArmParams = ArmParams()
    task: TaskParams = TaskParams()
    total_steps: Annotated[int, Field(ge=1_000, le=MAX_TRAIN_STEPS)] | None = Field(default=None, description="Environment steps; default: the preset's.")
    n_envs: Annotated[int, Field(ge=1, le=256)] | None = None
    activation: Literal["tanh", "relu"] = constants.DEFAULT_ACTIVATION
    seed: Annotated[int, Field(ge=0, le=2**31 - 1)] = 0
    checkpoint_every: Annotated[int, Field(ge=1, le=10_000)] = Field(default=10, description="Save a checkpoint every N PPO updates.")
    torch_threads: Annotated[int, Field(ge=1, le=64)] = 2
    shipped: bool = Field(
        default=False,
        description="Return the policy shipped in assets/policies for this arm and target set "
        "(its sidecar records the command that trained it) instead of training; "
        "trains as asked when none is shipped.",
    )
    snapshot_every: Annotated[int, Field(ge=1_000, le=MAX_TRAIN_STEPS)] | None = Field(
        default=None,
        exclude_if=lambda v: v is None,  # unset, it is left out of dumps: every earlier config reads and hashes as it did
        description="Also keep the policy's weights every this many steps along the run: the run's candidates for a selection (a train job stores each as a policy beside its result, snapshot_steps N).",
    )


def recorded_train_params(record: dict[str, Any]) -> TrainParams:
    """TrainParams as a stored policy's config holds them. A record without an arm geometry
    predates the field, when every policy was trained on the simplified hand, so it is read
    as that hand and not as today's default."""
    arm = record.get("arm") or {}
    if "geometry" not in arm:
        record = {**record, "arm": {**arm, "geometry": constants.UNRECORDED_ARM_GEOMETRY}}
    return TrainParams.model_validate(record)


class EvaluateParams(StrictModel):
    """Run a policy deterministically on a target set (paper table 3, policy rows)."""

    policy: Reference
    arm: ArmParams | None = Field(default=None, description="Default: the policy's own arm.")
    task: TaskParams = TaskParams()


class ExtractParams(StrictModel):
    """NMF synergies from a policy's actions on its learned targets (paper §2.3)."""

    policy: Reference
    arm: ArmParams | None = Field(default=None, description="The arm the trials are rolled out on. Default: the policy's own arm.")
    task: TaskParams | None = Field(default=None, description="Default: the policy's own targets.")
    max_synergies: Annotated[int, Field(ge=1, le=constants.MAX_SYNERGIES)] = constants.MAX_SYNERGIES
    max_iter: Annotated[int, Field(ge=10, le=20_000)] = constants.NMF_MAX_ITER
    max_iter_r2: Annotated[int, Field(ge=10, le=20_000)] = constants.NMF_MAX_ITER_R2


class CMAParams(StrictModel):
    """CMA-ES over activations h = |x| (paper §2.4)."""

    generations: Annotated[int, Field(ge=1, le=MAX_GENERATIONS)] = constants.CMA_GENERATIONS
    sigma0: Annotated[float, Field(gt=0.0, le=10.0)] = constants.CMA_SIGMA0
    popsize: Annotated[int, Field(ge=2, le=200)] | None = Field(default=None, description="Default: 4 + floor(3 ln L').")
    answer: Literal["mean", "best"] = Field(default="mean", description="The code keeps |mean| of the last distribution; 'best' keeps the best sample seen.")
    repeats: Annotated[int, Field(ge=1, le=MAX_REPEATS)] = 1
    seed: Annotated[int, Field(ge=0, le=2**31 - 1)] = 0
    engine: Literal["batched", "pycma"] = Field(
        default=constants.CMA_ENGINE,
        description="batched: many searches as stacked arrays, reproducing pycma's default CMA-ES to "
        "floating-point precision (bit for bit in our tests); pycma: one pycma object per search, the reference.",
    )
    stop: Literal["paper", "converged"] = Field(
        default="paper",
        description="paper: every search runs `generations` generations; converged: a search also ends "
        "as soon as pycma's tolfun, tolfunhist or tolx (below) would stop it, `generations` being the most.",
    )
    tolfun: Annotated[float, Field(ge=0.0, le=1.0)] = Field(
        default=CONVERGED_TOLFUN,
        description="converged rule: stop when the population's range of -G and that of the best -G over the last 10 + 30 N / popsize generations are both below this (pycma's tolfun).",
    )
    tolfunhist: Annotated[float, Field(ge=0.0, le=1.0)] = Field(
        default=CONVERGED_TOLFUNHIST,
        description="converged rule: stop when the best -G of the last 10 + 30 N / popsize generations (more than 9 of them) range below this (pycma's tolfunhist).",
    )
    tolx: Annotated[float, Field(ge=0.0, le=1.0)] = Field(
        default=CONVERGED_TOLX,
        description="converged rule: stop when sigma * sqrt(diag C) and sigma * p_c are below this in every coordinate (pycma's tolx).",
    )
    init: Literal["zero", "neighbour"] = Field(
        default="zero",
        description="zero: every search starts at mean 0 with sigma0; neighbour (error maps): a cell's "
        "searches start from the answers of its finished neighbouring cells, (L_h - 1, L_s) and (L_h, L_s - 1), "
        "zeros for the new synergy, each search from the one whose torques score best in the cell's own "
        "repertory, with step size neighbour_sigma0.",
    )
    neighbour_sigma0: Annotated[float, Field(gt=0.0, le=10.0)] = Field(default=NEIGHBOUR_SIGMA0, description="Initial step size of a warm-started search (init=neighbour).")

    def tolerances(self) -> Tolerances:
        """The converged rule's tolerances as the engine reads them (cma_batch.Tolerances)."""
        from .cma_batch import Tolerances  # pycma stays out of the API's imports

        return Tolerances(tolfun=self.tolfun, tolfunhist=self.tolfunhist, tolx=self.tolx)

    def unused_fields(self) -> set[str]:
        """The fields that change no number of these params' searches: the tolerances under
        the paper rule, the warm start's step size with zero starts (and the rule and the
        start themselves at the paper's values, so such params read as they did before
        either existed)."""
        unused = set()
        if self.stop == "paper":
            unused |= {"stop", "tolfun", "tolfunhist", "tolx"}
        if self.init == "zero":
            unused |= {"init", "neighbour_sigma0"}
        return unused


class RepertoryRef(StrictModel):
    """The first ``n_synergies`` synergies of one extraction."""

    source: Reference
    n_synergies: Annotated[int, Field(ge=0, le=constants.MAX_SYNERGIES)]


class GeneralizeParams(StrictModel):
    """Combine repertories W' = [W_1 ... W_k] and tune activations per target."""

    # "contains" states _some_synergies in the JSON schema: n_synergies are >= 0, so they
    # add up to at least 1 exactly when one of them is at least 1.
    repertories: Annotated[
        list[RepertoryRef],
        Field(
            min_length=1,
            max_length=4,
            json_schema_extra={
                "contains": {"type": "object", "properties": {"n_synergies": {"type": "integer", "minimum": 1}}, "required": ["n_synergies"]},
            },
        ),
    ]
    arm: ArmParams = ArmParams()
    task: TaskParams = TaskParams(target_set="frontal")
    cma: CMAParams = CMAParams()

    @model_validator(mode="after")
    def _some_synergies(self) -> Self:
        if sum(r.n_synergies for r in self.repertories) < 1:
            raise ValueError("repertories: the n_synergies must add up to at least 1")
        return self


class SweepParams(StrictModel):
    """Error map over (L_h, L_s) grids, each cell mean +/- s.d. over repeats x targets."""

    sources: Annotated[list[Reference], Field(min_length=2, max_length=2)] = Field(description="Two extractions: the first gives L_h, the second L_s.")
    arm: ArmParams = ArmParams()
    task: TaskParams = TaskParams(target_set="frontal")
    lh_values: Annotated[list[Annotated[int, Field(ge=0, le=constants.MAX_SYNERGIES)]], Field(min_length=1, max_length=9, json_schema_extra={"uniqueItems": True})] = list(range(9))
    ls_values: Annotated[list[Annotated[int, Field(ge=0, le=constants.MAX_SYNERGIES)]], Field(min_length=1, max_length=9, json_schema_extra={"uniqueItems": True})] = list(range(9))
    cma: CMAParams = CMAParams(repeats=constants.CMA_REPEATS)

    @field_validator("lh_values", "ls_values")
    @classmethod
    def _unique(cls, v: list[int]) -> list[int]:
        # A repeated value would search (and pay for) the same cells twice.
        if len(set(v)) != len(v):
            raise ValueError(f"values must be unique (got {v})")
        return v


# The jobs made of other jobs, in their own module; every caller imports them from here.
from .composite_params import MAX_CANDIDATES as MAX_CANDIDATES  # noqa: E402
from .composite_params import MAX_EXPERIMENT_CANDIDATES as MAX_EXPERIMENT_CANDIDATES  # noqa: E402
from .composite_params import ExperimentParams as ExperimentParams  # noqa: E402
from .composite_params import SelectParams as SelectParams  # noqa: E402
