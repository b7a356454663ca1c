"""The select kind as stages of child jobs, so more workers finish a selection sooner:
each candidate's own-plane errors and repertory are an ``extract`` job, and each round's
validation searches one ``generalize`` job per pair and validation set.

The rounds, the scores and the winner are ``synergy_core.selection``'s; a search gives the
same numbers whatever runs beside it, so the record is the one ``synergy select`` writes
for the same candidates (its batched rounds on one machine), the wall time apart:
``search_wall_s`` is the pair jobs' seconds added up.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from sqlalchemy.orm import Session

from synergy_core.params import ExtractParams, GeneralizeParams, RepertoryRef, SelectParams, TaskParams
from synergy_store import outputs
from synergy_store.models import Evaluation, Generalization, SynergySetRow

from .runner import JobContext
from .stage import Child, Done, Kids, Next, Step, child_output
from .steps import MissingInput, load_policy_row

PLANES = ("horizontal", "sagittal")
PREPARE_SPAN = 0.2  # of the job's bar: the candidates' rollouts and NMF; the rounds the rest


@dataclass
class Entry:
    """A candidate as the stages keep it in the job's state (``selection.Entrant``)."""

    name: str
    plane: str
    own_error_cm: float
    own_home_cm: float
    meta: dict[str, Any]
    synergy_id: str


@dataclass
class Rounds:
    """The selection so far: the candidates, what each round asked, every score in the
    order it was made, and the round whose pairs are out (``todo``)."""

    entries: list[Entry]
    asked: dict[str, list[tuple[str, str]]] = field(default_factory=dict)
    scores: list[dict[str, Any]] = field(default_factory=list)
    round: int = 0
    todo: list[tuple[str, str]] = field(default_factory=list)
    searches: int = 0
    wall_s: float = 0.0

    @classmethod
    def of(cls, state: dict[str, Any]) -> Rounds:
        r = state["rounds"]
        return cls(
            [Entry(**e) for e in r["entries"]],
            {k: [(h, s) for h, s in v] for k, v in r["asked"].items()},
            list(r["scores"]),
            int(r["round"]),
            [(h, s) for h, s in r["todo"]],
            int(r["searches"]),
            float(r["wall_s"]),
        )

    def state(self) -> dict[str, Any]:
        return {"rounds": asdict(self)}


def select_start(ctx: JobContext) -> Step:
    """Each candidate policy's own-plane trials and NMF, one extract job each (named by
    its policy id, as the selection names it)."""
    from synergy_core.selection import refuse_test_sets

    p = SelectParams.model_validate(ctx.params)
    refuse_test_sets(p.validation_sets)
    pending, children = [], []
    with ctx.reads() as s:
        for plane in PLANES:
            for i, ref in enumerate(getattr(p, plane)):
                row = load_policy_row(s, ref)
                if row.target_set != plane:
                    raise MissingInput(f"{plane}.{i}: policy {row.id} was trained on the {row.target_set} targets, not the {plane} ones")
                role = f"candidate:{plane}:{i}"
                pending.append({"name": str(row.id), "plane": plane, "role": role, "meta": {"policy_id": str(row.id), "steps": row.steps}})
                children.append(Child(role, "extract", ExtractParams(policy=str(row.id)).model_dump(mode="json")))
    message = f"{len(children)} candidates: their own-plane errors and repertories"
    return Next("candidates", children, (0.0, PREPARE_SPAN), message, {"pending": pending})


def select_prepared(ctx: JobContext, kids: Kids) -> Step:
    """Candidates rolled out and extracted: qualify them, hand out the first round."""
    by_role = {k.role: k for k in kids.values()}
    entries = []
    with ctx.reads() as s:
        for c in ctx.state["pending"]:
            kid = by_role[c["role"]]
            evaluation = outputs.load_evaluation(s, child_output(s, Evaluation, kid))
            own, home = float(np.mean(evaluation.target_error_cm)), float(np.mean(evaluation.home_error_cm))
            entries.append(Entry(c["name"], c["plane"], own, home, c["meta"], str(child_output(s, SynergySetRow, kid).id)))
    return _next_round(SelectParams.model_validate(ctx.params), Rounds(entries), ctx)


def select_round_scored(ctx: JobContext, kids: Kids) -> Step:
    """A round's pair jobs finished: score its pairs, then the next round, or the winner."""
    from synergy_core.selection import ROUNDS, pair_score

    p = SelectParams.model_validate(ctx.params)
    rounds = Rounds.of(ctx.state)
    by_role = {k.role: k for k in kids.values()}
    with ctx.reads() as s:
        found = {role: outputs.load_generalization(s, child_output(s, Generalization, k)) for role, k in by_role.items()}
    for j, pair in enumerate(rounds.todo):
        errors = {vs: found[_pair_role(rounds.round, j, vs)].target_error_cm for vs in p.validation_sets}
        rounds.scores.append(asdict(pair_score(pair, errors, ROUNDS[rounds.round])))
        rounds.searches += sum(int(e.size) for e in errors.values())
    rounds.wall_s += sum((k.finished_at - k.started_at).total_seconds() for k in kids.values() if k.started_at and k.finished_at)
    rounds.round += 1
    return _next_round(p, rounds, ctx)


def _next_round(p: SelectParams, rounds: Rounds, ctx: JobContext) -> Step:
    """Hand out the next round that has a pair not scored yet; with none left, the winner."""
    from synergy_core.selection import ROUNDS, Entrants, PairScore, round_message, round_pairs, selection_result, unscored

    entrants = Entrants.enter([e for e in rounds.entries if e.plane == "horizontal"], [e for e in rounds.entries if e.plane == "sagittal"], p)
    scores = {(d["horizontal"], d["sagittal"]): PairScore(**d) for d in rounds.scores}
    marks = entrants.round_marks(p.top)
    synergies = {e.name: e.synergy_id for e in rounds.entries}
    while rounds.round < len(ROUNDS):
        name = ROUNDS[rounds.round]
        pairs = round_pairs(name, entrants, rounds.asked, scores, p.top)
        rounds.asked[name] = pairs
        rounds.todo = unscored(pairs, scores)
        if rounds.todo:
            children = [Child(_pair_role(rounds.round, j, vs), "generalize", _pair_params(p, synergies, pair, vs)) for j, pair in enumerate(rounds.todo) for vs in p.validation_sets]
            span = (PREPARE_SPAN + (1 - PREPARE_SPAN) * marks[rounds.round], PREPARE_SPAN + (1 - PREPARE_SPAN) * marks[rounds.round + 1])
            return Next(name, children, span, round_message(name, pairs), rounds.state())
        rounds.round += 1
    result = selection_result(entrants, list(scores.values()), p, rounds.searches, rounds.wall_s)
    ctx.reporter(1.0, f"selection: {result.chosen[0]} + {result.chosen[1]}, validation {result.winner.score:.3f} cm")

    def write(s: Session) -> None:
        outputs.save_selection(s, ctx.job_id, result.record())

    return Done(write)


def _pair_role(round_index: int, j: int, validation_set: str) -> str:
    return f"pair:{round_index}:{j}:{validation_set}"


def _pair_params(p: SelectParams, synergies: dict[str, str], pair: tuple[str, str], validation_set: str) -> dict[str, Any]:
    """One pair's searches on one validation set at the validation cell, as the selection's."""
    lh, ls = p.cell
    reps = [RepertoryRef(source=synergies[pair[0]], n_synergies=lh), RepertoryRef(source=synergies[pair[1]], n_synergies=ls)]
    return GeneralizeParams(repertories=reps, arm=p.arm, task=TaskParams(target_set=validation_set), cma=p.cma).model_dump(mode="json")


# stage whose children just finished: what comes next
SELECT_STAGES = {"candidates": select_prepared, "horizontal": select_round_scored, "sagittal": select_round_scored, "top": select_round_scored}
