"""Params of the jobs made of other jobs: a selection among candidate policies, and the
whole experiment. Re-exported by ``params``, where every caller imports them from."""

from __future__ import annotations

from typing import Annotated, Literal, Self

from pydantic import Field, field_validator, model_validator

from . import constants
from .budgets import TrainPresetName
from .params import (
    MAX_GENERATIONS,
    MAX_REPEATS,
    MAX_TRAIN_STEPS,
    ArmGeometry,
    ArmParams,
    BodyChoice,
    CMAParams,
    Reference,
    StrictModel,
    TargetSetName,
    ValidationSetName,
    _DefaultBodyUnwritten,
)

MAX_CANDIDATES = 64
MAX_EXPERIMENT_CANDIDATES = 8  # seeds per plane and arm: with checkpoints, up to 8 x 8 candidates a plane


class SelectParams(StrictModel):
    """Choose a pair of repertories among candidates by their validation score: the mean
    target error of the combined repertories at ``cell`` on the validation planes (never on
    frontal or upper). The rule is ``synergy_core.selection``'s."""

    horizontal: Annotated[list[Reference], Field(min_length=1, max_length=MAX_CANDIDATES, json_schema_extra={"uniqueItems": True})] = Field(
        description="Candidate horizontal policies (files, policy ids, or the train jobs that made them)."
    )
    sagittal: Annotated[list[Reference], Field(min_length=1, max_length=MAX_CANDIDATES, json_schema_extra={"uniqueItems": True})] = Field(
        description="Candidate sagittal policies (files, policy ids, or the train jobs that made them)."
    )
    arm: ArmParams = Field(default=ArmParams(), description="The arm the validation searches run on (each repertory is extracted on its policy's own arm).")
    validation_sets: Annotated[list[ValidationSetName], Field(min_length=1, max_length=2, json_schema_extra={"uniqueItems": True})] = Field(
        default=["lower", "tilted"],
        description="The planes the pairs are scored on: validation sets only (lower, tilted); the test sets frontal and upper are refused.",
    )
    cell: tuple[Annotated[int, Field(ge=1, le=constants.MAX_SYNERGIES)], Annotated[int, Field(ge=1, le=constants.MAX_SYNERGIES)]] = Field(
        default=(5, 5), description="(L_h, L_s): the validation cell, fixed before any test cell is seen."
    )
    qualify_cm: Annotated[float, Field(ge=0.1, le=20.0)] = Field(default=1.0, description="A candidate qualifies if its policy reaches its own targets within this (mean, cm).")
    qualify_slack_cm: Annotated[float, Field(ge=0.0, le=5.0)] = Field(
        default=0.1, description="Where no candidate of a plane qualifies, the bound becomes that plane's best own-plane error plus this."
    )
    top: Annotated[int, Field(ge=1, le=8)] = Field(default=3, description="The best of each plane's round scored against each other in full (top x top pairs).")
    cma: CMAParams = Field(default=CMAParams(repeats=2), description="The validation searches (repeats per target, generations, stopping rule).")

    @field_validator("validation_sets", "horizontal", "sagittal")
    @classmethod
    def _distinct(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError(f"values must be unique (got {v})")
        return v


class ExperimentParams(_DefaultBodyUnwritten):
    """The paper end to end: two policies, synergies, sweeps, table 3, figures."""

    preset: Literal["smoke", "demo", "fast", "paper"] = Field(
        default="smoke",
        description="smoke: minutes, tiny budgets; demo: the shipped policies, the paper's cells only; "
        "fast: the paper's budgets with the fast PPO preset, maps under the converged rule (map_rule); "
        "paper: the paper's PPO budget too, and the paper's 500 generations everywhere.",
    )
    seed: Annotated[int, Field(ge=0, le=2**31 - 1)] = 0
    shipped_policies: bool | None = Field(
        default=None,
        description="Load the policies shipped in assets/policies (by arm and target set) instead of training them; default: the preset's (only demo). A policy not shipped is trained.",
    )
    horizontal_policy: Reference | None = Field(default=None, description="Load instead of training.")
    sagittal_policy: Reference | None = Field(default=None, description="Load instead of training.")
    train_preset: TrainPresetName | None = Field(default=None, description="The PPO recipe the policies it trains use (TrainParams.preset); default: the preset's.")
    train_steps: Annotated[int, Field(ge=1_000, le=MAX_TRAIN_STEPS)] | None = None
    generations: Annotated[int, Field(ge=1, le=MAX_GENERATIONS)] | None = None
    repeats: Annotated[int, Field(ge=1, le=MAX_REPEATS)] | None = None
    grid_max: Annotated[int, Field(ge=1, le=constants.MAX_SYNERGIES)] | None = Field(default=None, description="Sweep L_h, L_s over 0..grid_max; default: the preset's.")
    arm_transfer: bool | None = Field(default=None, description="Also run the shorter/longer-arm rows.")
    body: BodyChoice | None = Field(
        default=None,
        description="The body every policy of the experiment is trained, evaluated and searched on (ArmParams.body); default: the authors' arm. The arm transfer rows need a body the link lengths size (authors, authors_muscles).",
    )
    arm_geometry: ArmGeometry | None = Field(
        default=None,
        description="The hand of every arm the experiment trains, evaluates and searches on (ArmParams.geometry); default: ArmParams'. The shipped policies were trained on the authors' hand: on another hand none is shipped, so shipped_policies trains them.",
    )
    saved_cells_only: bool = Field(
        default=False,
        description="Sweep only the map cells an earlier run into the same folder saved (replayed exactly), leaving the others blank: a report of a long run part-way (CLI only).",
    )
    map_rule: Literal["paper", "converged"] | None = Field(
        default=None,
        description="paper: every CMA-ES search runs the generations from 0; converged: searches end once "
        "converged (CMAParams.stop) and map cells start from their neighbours (CMAParams.init). "
        "Default: the preset's (converged for fast, paper for the others).",
    )
    sweep_sets: Annotated[list[TargetSetName], Field(min_length=1, max_length=6)] | None = Field(
        default=None,
        description="The target sets whose error maps to sweep; default: the preset's (all four, the new planes first; demo: frontal and upper).",
    )
    candidates: Annotated[int, Field(ge=1, le=MAX_EXPERIMENT_CANDIDATES)] = Field(
        default=1,
        exclude_if=lambda v: v == 1,  # the default is left out of dumps: an experiment without a selection records as before
        description="Policies trained per plane and arm, at the policy's seed + 10 k (k = 0..candidates-1). With more than one, or with checkpoint_every, "
        "a selection stage chooses each arm's pair on the validation planes (lower, tilted; SelectParams' rule, on the original arm) before the analysis. 1: no selection.",
    )
    checkpoint_every: Annotated[int, Field(ge=1_000, le=MAX_TRAIN_STEPS)] | None = Field(
        default=None,
        exclude_if=lambda v: v is None,
        description="Also make candidates of the weights every this many steps along each candidate's run (TrainParams.snapshot_every). Default: each run's final policy only.",
    )

    @property
    def selecting(self) -> bool:
        """Whether a selection stage chooses the policies among candidates."""
        return self.candidates > 1 or self.checkpoint_every is not None

    @model_validator(mode="after")
    def _candidates_are_trained(self) -> Self:
        if not self.selecting:
            return self
        if self.horizontal_policy or self.sagittal_policy:
            raise ValueError("candidates, checkpoint_every: a selection trains its candidates; leave horizontal_policy and sagittal_policy unset")
        if self.shipped_policies:
            raise ValueError("candidates, checkpoint_every: a selection trains its candidates; one policy per plane is shipped (shipped_policies: false)")
        if self.checkpoint_every is not None:
            from .budgets import EXPERIMENT_PRESETS
            from .ppo_presets import PPO_PRESETS

            steps = self.train_steps or PPO_PRESETS[self.train_preset or EXPERIMENT_PRESETS[self.preset].train_preset].total_steps
            per_plane = self.candidates * max(1, steps // self.checkpoint_every)
            if per_plane > MAX_CANDIDATES:
                raise ValueError(f"checkpoint_every: {self.candidates} runs x {steps // self.checkpoint_every} snapshots = {per_plane} candidates a plane; at most {MAX_CANDIDATES}")
        return self
