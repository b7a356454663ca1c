"""PPO hyperparameters per preset (paper §2.3, table 2; the authors' published trainer).

``PPOHyperparams`` is the whole recipe of one training run, typed and documented field by
field; ``PPO_PRESETS`` names the four recipes and ``resolve`` applies the few
``TrainParams`` overrides (total steps, envs, activation). SB3 names are kept where they
exist (``n_steps``, ``batch_size`` ...). A recipe is recorded in ``TrainResult.config`` as
``model_dump(mode="json")``, in field order; ``PPOHyperparams.from_record`` reads such a
record back, older ones included (fields added since take their defaults).
"""

from __future__ import annotations

from collections.abc import Iterator, KeysView, Mapping
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from . import constants
from .params import TrainParams


class NetArch(BaseModel):
    """Hidden layer widths of the actor (``pi``) and the critic (``vf``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    pi: list[Annotated[int, Field(ge=1)]] = Field(default_factory=lambda: list(constants.PPO_HIDDEN))
    vf: list[Annotated[int, Field(ge=1)]] = Field(default_factory=lambda: list(constants.PPO_HIDDEN))


class PPOHyperparams(BaseModel):
    """One PPO recipe. Read as attributes, or as a mapping of field names as on the JSON
    record a run keeps; ``hp | {"name": value}`` is a validated copy."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    total_steps: Annotated[int, Field(ge=1)] = Field(description="Environment steps of the whole run.")
    n_envs: Annotated[int, Field(ge=1)] = Field(description="Lock-step environments per rollout.")
    n_steps: Annotated[int, Field(ge=1)] = Field(description="Steps per environment per rollout (whole 100-step episodes).")
    batch_size: Annotated[int, Field(ge=1)] = Field(description="Samples per gradient step.")
    update: Literal["sb3", "spinning_up"] = Field(
        default="sb3",
        description="Whose PPO update: SB3's (actor and critic from one summed loss) or Spinning Up's (training/spinning_up.py: the actor stops on KL, the critic always takes n_epochs).",
    )
    n_epochs: Annotated[int, Field(ge=1)] = Field(description="Passes over each rollout (Spinning Up: the most actor steps).")
    target_kl: Annotated[float, Field(gt=0.0)] | None = Field(description="KL(old || new) that ends an update early; None: never.")
    gamma: Annotated[float, Field(ge=0.0, le=1.0)] = Field(description="Discount factor.")
    gae_lambda: Annotated[float, Field(ge=0.0, le=1.0)] = Field(description="GAE lambda.")
    clip_range: Annotated[float, Field(gt=0.0)] = Field(description="PPO's ratio clip epsilon at the start.")
    clip_final_fraction: Annotated[float, Field(gt=0.0, le=1.0)] = Field(default=1.0, description="The clip epsilon decays linearly to this fraction of itself by the last update (1: constant).")
    learning_rate: Annotated[float, Field(gt=0.0)] = Field(description="Adam's rate for the actor at the start.")
    lr_final_fraction: Annotated[float, Field(ge=0.0, le=1.0)] = Field(description="The rate decays linearly to this fraction of itself by the last update (1: constant).")
    vf_lr_scale: Annotated[float, Field(gt=0.0)] = Field(description="The critic's learning rate over the actor's.")
    vf_coef: Annotated[float, Field(ge=0.0)] = Field(description="Value loss weight in SB3's summed loss.")
    ent_coef: Annotated[float, Field(ge=0.0)] = Field(description="Entropy bonus weight.")
    max_grad_norm: Annotated[float, Field(gt=0.0)] = Field(description="Gradient norm clip.")
    normalize_advantage: bool = Field(description="Advantages normalised over each minibatch.")
    log_std_init: float = Field(description="Initial log standard deviation of the Gaussian policy (of full torque).")
    log_std_final: float | None = Field(
        default=None,
        description="None: the log standard deviation is learned from log_std_init. A number: it is not learned but set before each rollout, going linearly from log_std_init to this by the last one.",
    )
    ortho_init: bool = Field(description="SB3's orthogonal initialisation (False: PyTorch's default).")
    normalize_obs: bool = Field(description="Fixed input scaling inside the network (policy.ObsScaler).")
    reward_scale: Annotated[float, Field(gt=0.0)] = Field(description="Rewards are multiplied by this before PPO sees them.")
    effort_on: Literal["clipped", "raw"] = Field(default="clipped", description="The effort term on the clipped control or on the raw sampled action (the authors').")
    average_tail: Annotated[float, Field(ge=0.0, lt=1.0)] = Field(
        default=0.0,
        description="The policy a run returns is the mean of its weights after every update in this last fraction of the steps (tail averaging; 0: the last update's weights).",
    )
    eval_every: Annotated[int, Field(ge=0)] = Field(description="Deterministic errors in the learning curve every N updates (0: never).")
    activation: Literal["tanh", "relu"] = Field(default=constants.DEFAULT_ACTIVATION, description="Hidden units' activation.")
    net_arch: NetArch = Field(default_factory=NetArch, description="Hidden layer widths.")

    # Read as a mapping of field names, like the JSON record: hp["n_envs"], set(hp), {**hp}.
    def __getitem__(self, name: str) -> Any:
        if name not in type(self).model_fields:
            raise KeyError(name)
        value = getattr(self, name)
        return value.model_dump() if isinstance(value, BaseModel) else value

    def __iter__(self) -> Iterator[str]:  # type: ignore[override]  # names, as a mapping's
        return iter(type(self).model_fields)

    def __len__(self) -> int:
        return len(type(self).model_fields)

    def keys(self) -> KeysView[str]:
        return type(self).model_fields.keys()

    def get(self, name: str, default: Any = None) -> Any:
        return self[name] if name in type(self).model_fields else default

    def __or__(self, changes: Mapping[str, Any]) -> PPOHyperparams:
        return type(self).model_validate(self.model_dump() | dict(changes))

    @classmethod
    def from_record(cls, record: Mapping[str, Any]) -> PPOHyperparams:
        """The recipe a run's ``config["hyperparams"]`` records."""
        return cls.model_validate(dict(record))

    def record(self) -> dict[str, Any]:
        """JSON-able, in field order: what ``TrainResult.config["hyperparams"]`` holds."""
        return self.model_dump(mode="json")


PPO_PRESETS: dict[str, PPOHyperparams] = {
    # The authors' Spinning Up recipe mapped onto SB3. Where SB3 differs, the comment says how.
    "paper": PPOHyperparams(
        total_steps=30_000_000,  # table 2: 3000 epochs x 10 000 steps
        # 100 envs x 100 steps = 10 000 steps per update = 100 whole episodes, as the code's
        # "epoch"; lock-step 100-step episodes never cut a rollout mid-episode.
        n_envs=100,
        n_steps=100,
        batch_size=10_000,  # full batch: one gradient step per pass, as Spinning Up
        # Spinning Up's update (training/spinning_up.py), not SB3's: per update the actor
        # takes up to n_epochs = 80 full-batch steps, stopping once KL(old || new), Spinning
        # Up's mean(logp_old - logp), passes 1.5 target_kl = 0.015; then the critic always
        # takes 80, on the discounted reward-to-go. SB3's update stops both together, and
        # under this recipe soon after one step: a 30 M-step run stalled at 7-10 cm.
        update="spinning_up",
        n_epochs=80,
        target_kl=0.01,
        gamma=0.99,
        gae_lambda=0.97,
        clip_range=0.2,
        # SB3 has one optimizer and one learning rate; we give the critic's parameter group
        # vf_lr_scale x the rate (1e-3 / 3e-4), so both of table 2's rates hold.
        learning_rate=3e-4,
        lr_final_fraction=1.0,  # constant, as Spinning Up
        vf_lr_scale=1e-3 / 3e-4,
        vf_coef=1.0,  # unused by the Spinning Up update: actor and critic step apart
        ent_coef=0.0,
        max_grad_norm=1e6,  # Spinning Up does not clip gradients
        normalize_advantage=True,  # Spinning Up normalises advantages (over the batch)
        log_std_init=constants.PPO_LOG_STD_INIT,
        ortho_init=False,  # Spinning Up keeps PyTorch's default init
        normalize_obs=False,  # the code scales neither observations nor rewards
        reward_scale=1.0,
        # The authors' PPO hands its raw Gaussian sample to the reward, which squares it;
        # MuJoCo clamps the control only inside the physics, so exploration beyond the
        # bounds is paid for.
        effort_on="raw",
        eval_every=10,  # ours: deterministic errors in the learning curve every N updates
    ),
    # About 1 cm at the 8 horizontal targets in minutes on 2 cores (the base the recipe
    # search's overrides start from). Measured on 2M-step runs (results/fast_preset/NOTES.md):
    # gradient passes per sample won most (5 -> 10 -> 20 epochs: 2.7 -> 1.0 -> 0.89 cm),
    # smaller updates next (256 -> 64 envs); lambda 0.9, gamma 1, log-std -1.6, 32 envs or
    # rewards x 100 did worse, ReLU the same as tanh. 3M steps at 10 epochs plateaued at 1.1 cm.
    "quick": PPOHyperparams(
        total_steps=2_000_000,
        n_envs=64,  # 6400 steps per update: more, smaller updates than the paper's 10 000
        n_steps=100,  # one whole episode per env per update
        batch_size=1600,  # 4 minibatches x 20 epochs = 80 gradient steps per update
        update="sb3",  # SB3's PPO update: actor and critic from one summed loss
        n_epochs=20,  # the update dominates wall time, but each sample is worth 20 passes
        target_kl=None,  # no KL stop: it cut late updates short in the paper recipe
        gamma=0.99,
        gae_lambda=0.97,  # 0.9 learnt the target step (50 steps away) much slower
        clip_range=0.2,
        learning_rate=1e-3,
        lr_final_fraction=0.05,  # linear decay: the last sub-cm comes as the rate falls
        vf_lr_scale=1.0,
        vf_coef=0.5,
        ent_coef=0.0,
        max_grad_norm=0.5,
        normalize_advantage=True,
        log_std_init=-1.0,  # std 0.37 of full torque; -0.5 wastes effort, -1.6 explores too little
        ortho_init=True,
        # Targets differ by only +-15 cm in the raw obs: fixed scaling (policy.ObsScaler)
        # lets the net tell them apart; rewards x 20 put the critic's targets near 1 (the
        # raw returns are ~0.05), which suits Adam's step sizes.
        normalize_obs=True,
        reward_scale=20.0,
        effort_on="clipped",
        eval_every=10,
    ),
}
# Better than the paper's own policies in 9-13 min alone on 2 cores, 17 on a slower day
# (results/fast_headline): quick with the recipe search's winning overrides
# (docs/training.md), each a line of its table. Under the authors' penalty on the raw
# sampled action a narrower net takes twice the steps in the same time; sigma is scheduled
# rather than learned, from 0.27 to 0.01 of full torque; the returned weights average the
# last tenth of the updates, whose evaluations still wander; and with gamma 1 PPO pursues G
# itself (eq. 2.15), whose optimum lies 0.05-0.06 cm below that of the discounted sum.
PPO_PRESETS["fast"] = PPO_PRESETS["quick"] | {
    "total_steps": 8_000_000,
    "effort_on": "raw",
    "log_std_init": -1.3,
    "net_arch": {"pi": [128, 128], "vf": [128, 128]},
    "log_std_final": -4.6,
    "average_tail": 0.1,
    "gamma": 1.0,
}
# A tiny budget for tests and demos (~30 s on 2 cores): the quick recipe at half the epochs,
# cut short. No accuracy expected (about 5 cm).
PPO_PRESETS["smoke"] = PPO_PRESETS["quick"] | {"total_steps": 320_000, "n_epochs": 10}


def resolve(params: TrainParams) -> PPOHyperparams:
    """The preset's recipe with ``params`` overrides applied."""
    preset = PPO_PRESETS[params.preset]
    changes: dict[str, Any] = {"activation": params.activation}
    if params.n_envs is not None:
        # Keep the preset's number of minibatches per update when the batch size changes.
        minibatches = max(1, preset.n_envs * preset.n_steps // preset.batch_size)
        changes |= {"n_envs": params.n_envs, "batch_size": max(1, params.n_envs * preset.n_steps // minibatches)}
    if params.total_steps is not None:
        changes["total_steps"] = params.total_steps
    return preset | changes
