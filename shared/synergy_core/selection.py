"""Choosing a pair of repertories by how they generalise, on planes kept for choosing.

The paper's claim is generalisation: combined repertories reach planes neither policy
learned. So candidates (seeds, checkpoints along a run, recipes) are chosen on the
validation planes ``lower`` and ``tilted`` (spec §3, ``budgets.VALIDATION_SETS``), never on
the test planes frontal and upper, at a validation cell fixed before any test cell is seen.

The rule (``SelectParams``), written down once:

1. A candidate *qualifies* if its policy reaches its own plane's targets within
   ``qualify_cm`` (mean over the targets, deterministic policy). Where no candidate of a
   plane does (the reward's own optimum may lie above the bound), that plane's bound
   becomes its best candidate's error plus ``qualify_slack_cm``; the result says so.
2. A pair's *validation score* V is the mean, over the validation sets, of the mean target
   error (cm) over ``cma.repeats`` x 8 targets at the cell (L_h, L_s) = ``cell``.
3. Scoring all pairs is quadratic, so it goes in rounds: every qualified horizontal
   candidate beside the sagittal one that reaches its own plane best; every qualified
   sagittal candidate beside the horizontal winner of that round; then the ``top`` x
   ``top`` pairs of the two rounds' best, in full. A pair scored once is never rescored.
4. The pair with the lowest V wins. Ties (V equal to within ``TIE_CM``) go to the pair
   whose policies reach their own planes better (the sum of the two errors), then to the
   names' order.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .bodies import body_of
from .budgets import VALIDATION_SETS
from .generalize import SearchGroup, Simulators, combine, run_searches
from .params import SelectParams, TaskParams
from .progress import Reporter
from .results import ExtractionResult
from .task import ReachingTask

TIE_CM = 5e-4  # scores equal to the third decimal, as the tables print them


@dataclass
class Candidate:
    """One candidate repertory: its policy's own-plane errors and its extraction."""

    name: str
    plane: str
    own_error_cm: float
    own_home_cm: float
    extraction: ExtractionResult
    meta: dict[str, Any] = field(default_factory=dict)  # seed, steps, source: carried to the result


@dataclass
class PairScore:
    horizontal: str
    sagittal: str
    per_set_cm: dict[str, float]
    per_set_std_cm: dict[str, float]
    round: str

    @property
    def score(self) -> float:
        return float(np.mean(list(self.per_set_cm.values())))

    def record(self) -> dict[str, Any]:
        return {"horizontal": self.horizontal, "sagittal": self.sagittal, "score_cm": self.score, "per_set_cm": self.per_set_cm, "per_set_std_cm": self.per_set_std_cm, "round": self.round}


@dataclass
class SelectionResult:
    """Every candidate with its own-plane errors and whether it qualified, every pair
    scored with its validation errors, and the chosen pair."""

    candidates: list[dict[str, Any]]
    pairs: list[PairScore]
    chosen: tuple[str, str]
    bounds_cm: dict[str, float]
    rule: dict[str, Any]
    searches: int
    search_wall_s: float

    def record(self) -> dict[str, Any]:
        return {
            "chosen": {"horizontal": self.chosen[0], "sagittal": self.chosen[1]},
            "candidates": self.candidates,
            "pairs": [p.record() for p in self.pairs],
            "bounds_cm": self.bounds_cm,
            "rule": self.rule,
            "searches": self.searches,
            "search_wall_s": self.search_wall_s,
        }


def refuse_test_sets(sets: Sequence[str]) -> None:
    """Selection scores on validation sets only: anything else raises ``ValueError``."""
    bad = [s for s in sets if s not in VALIDATION_SETS]
    if bad:
        raise ValueError(f"validation_sets: {', '.join(bad)} cannot be chosen on; a selection scores only on the validation sets {', '.join(VALIDATION_SETS)} (frontal and upper are the test sets)")


def qualification_bounds(candidates: Sequence[Candidate], params: SelectParams) -> dict[str, float]:
    """Per plane: ``qualify_cm``, or the plane's best own-plane error plus the slack where
    no candidate reaches the bound (rule 1)."""
    bounds = {}
    for plane in sorted({c.plane for c in candidates}):
        best = min(c.own_error_cm for c in candidates if c.plane == plane)
        bounds[plane] = params.qualify_cm if best <= params.qualify_cm else best + params.qualify_slack_cm
    return bounds


class PairScorer:
    """Validation scores of pairs, batched: all the searches of a round run in one
    ``run_searches`` per validation set, shared over the cores; each pair is scored once."""

    def __init__(self, params: SelectParams, reporter: Reporter | None = None):
        refuse_test_sets(params.validation_sets)
        self.params = params
        self.reporter = reporter or Reporter()
        body = body_of(params.arm)
        self.sims = {s: Simulators.build(body, ReachingTask.from_params(TaskParams(target_set=s), body)) for s in params.validation_sets}
        self.scores: dict[tuple[str, str], PairScore] = {}
        self.searches = 0
        self.wall_s = 0.0

    def close(self) -> None:
        for sims in self.sims.values():
            sims.close()

    def score(self, pairs: Sequence[tuple[Candidate, Candidate]], round_name: str, reporter: Reporter | None = None) -> list[PairScore]:
        """Score the pairs not scored yet; return every asked pair's score."""
        reporter = reporter or self.reporter
        todo: list[tuple[Candidate, Candidate]] = []
        for h, s in pairs:
            if (h.name, s.name) not in self.scores and all((h.name, s.name) != (a.name, b.name) for a, b in todo):
                todo.append((h, s))
        lh, ls = self.params.cell
        t0 = time.monotonic()
        per_set: dict[str, list[Any]] = {}
        for k, (name, sims) in enumerate(self.sims.items()):
            groups = [SearchGroup(W=combine([h.extraction.repertory(lh), s.extraction.repertory(ls)]), targets=sims.task.targets, repeats=self.params.cma.repeats) for h, s in todo]
            sub = reporter.sub(k / len(self.sims), (k + 1) / len(self.sims))
            per_set[name] = run_searches(groups, sims, self.params.cma, sub, keep_history=False) if groups else []
            self.searches += sum(g.n_searches for g in groups)
        self.wall_s += time.monotonic() - t0
        for i, (h, s) in enumerate(todo):
            errors = {name: per_set[name][i].target_error_cm for name in self.sims}
            self.scores[(h.name, s.name)] = PairScore(h.name, s.name, {n: float(np.mean(e)) for n, e in errors.items()}, {n: float(np.std(e)) for n, e in errors.items()}, round_name)
        return [self.scores[(h.name, s.name)] for h, s in pairs]


def _ranked(scores: Sequence[PairScore], own: dict[str, float]) -> list[PairScore]:
    """Best first by rule 4: V, then (to within TIE_CM) the own-plane errors, then names."""
    ordered = sorted(scores, key=lambda p: (p.score, own[p.horizontal] + own[p.sagittal], p.horizontal, p.sagittal))
    if not ordered:
        return ordered
    best = ordered[0].score
    tied = [p for p in ordered if p.score - best < TIE_CM]
    return sorted(tied, key=lambda p: (own[p.horizontal] + own[p.sagittal], p.horizontal, p.sagittal)) + [p for p in ordered if p.score - best >= TIE_CM]


def select_pair(horizontal: Sequence[Candidate], sagittal: Sequence[Candidate], params: SelectParams, reporter: Reporter | None = None) -> SelectionResult:
    """Choose a (horizontal, sagittal) pair of repertories by the rule of this module."""
    refuse_test_sets(params.validation_sets)
    reporter = reporter or Reporter()
    everyone = [*horizontal, *sagittal]
    names = [c.name for c in everyone]
    if len(set(names)) != len(names):
        raise ValueError("candidates: every candidate needs its own name")
    bounds = qualification_bounds(everyone, params)
    qualified_h = [c for c in horizontal if c.own_error_cm <= bounds[c.plane]]
    qualified_s = [c for c in sagittal if c.own_error_cm <= bounds[c.plane]]
    own = {c.name: c.own_error_cm for c in everyone}
    scorer = PairScorer(params, reporter)
    # Progress in proportion to the pairs each round may score.
    n_top = min(params.top, len(qualified_h)) * min(params.top, len(qualified_s))
    total = len(qualified_h) + len(qualified_s) + n_top
    marks = np.cumsum([0, len(qualified_h), len(qualified_s), n_top]) / total
    try:
        anchor_s = min(qualified_s, key=lambda c: (c.own_error_cm, c.name))
        reporter(0.0, f"selection: {len(qualified_h)} horizontal candidates beside {anchor_s.name}")
        round_h = scorer.score([(h, anchor_s) for h in qualified_h], "horizontal", reporter.sub(marks[0], marks[1]))
        best_h = next(c for c in qualified_h if c.name == _ranked(round_h, own)[0].horizontal)
        reporter(marks[1], f"selection: {len(qualified_s)} sagittal candidates beside {best_h.name}")
        round_s = scorer.score([(best_h, s) for s in qualified_s], "sagittal", reporter.sub(marks[1], marks[2]))
        top_h = [p.horizontal for p in _ranked(round_h, own)[: params.top]]
        top_s = [p.sagittal for p in _ranked(round_s, own)[: params.top]]
        by_name = {c.name: c for c in everyone}
        reporter(marks[2], f"selection: the top {len(top_h)} x {len(top_s)} pairs")
        scorer.score([(by_name[h], by_name[s]) for h in top_h for s in top_s], "top", reporter.sub(marks[2], marks[3]))
        pairs = list(scorer.scores.values())
        winner = _ranked(pairs, own)[0]
    finally:
        scorer.close()
    reporter(1.0, f"selection: {winner.horizontal} + {winner.sagittal}, validation {winner.score:.3f} cm")
    candidates = [{"name": c.name, "plane": c.plane, "own_error_cm": c.own_error_cm, "own_home_cm": c.own_home_cm, "qualified": c.own_error_cm <= bounds[c.plane], **c.meta} for c in everyone]
    rule = {
        "validation_sets": list(params.validation_sets),
        "cell": list(params.cell),
        "repeats": params.cma.repeats,
        "generations": params.cma.generations,
        "stop": params.cma.stop,
        "qualify_cm": params.qualify_cm,
        "qualify_slack_cm": params.qualify_slack_cm,
        "top": params.top,
        "tie_cm": TIE_CM,
    }
    return SelectionResult(candidates, pairs, (winner.horizontal, winner.sagittal), bounds, rule, scorer.searches, scorer.wall_s)


def prepare_candidate(name: str, policy: Any, meta: dict[str, Any] | None = None) -> Candidate:
    """A candidate from a policy (a ``PolicyHandle`` that knows its arm and targets): its
    errors on its own plane, and its repertory extracted from those trials as the final
    policy's is (``extract_synergies`` with the default NMF budget)."""
    from .evaluation import evaluate_policy
    from .params import ExtractParams
    from .synergies import extract_synergies

    own = policy.train_params
    evaluation = evaluate_policy(policy, own.task, own.arm)
    extraction = extract_synergies(evaluation.actions, ExtractParams(policy=name), body_of(own.arm).split)
    return Candidate(
        name=name,
        plane=own.task.target_set,
        own_error_cm=float(np.mean(evaluation.target_error_cm)),
        own_home_cm=float(np.mean(evaluation.home_error_cm)),
        extraction=extraction,
        meta=dict(meta or {}),
    )
