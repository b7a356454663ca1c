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
from typing import Any, Protocol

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

    @property
    def winner(self) -> PairScore:
        return next(p for p in self.pairs if (p.horizontal, p.sagittal) == self.chosen)


def refuse_test_sets(sets: Sequence[str]) -> None:
    """Selection scores on validation sets only: anything else raises ``ValueError``."""
    bad = [s for s in sets if s not in VALIDATION_SETS]
    if bad:
        raise ValueError(f"validation_sets: {', '.join(bad)} cannot be chosen on; a selection scores only on the validation sets {', '.join(VALIDATION_SETS)} (frontal and upper are the test sets)")


class Entrant(Protocol):
    """What the rounds need of a candidate (a ``Candidate``, or a service's record of one)."""

    name: str
    plane: str
    own_error_cm: float
    own_home_cm: float
    meta: dict[str, Any]


def qualification_bounds(candidates: Sequence[Entrant], params: SelectParams) -> dict[str, float]:
    """Per plane: ``qualify_cm``, or the plane's best own-plane error plus the slack where
    no candidate reaches the bound (rule 1)."""
    bounds = {}
    for plane in sorted({c.plane for c in candidates}):
        best = min(c.own_error_cm for c in candidates if c.plane == plane)
        bounds[plane] = params.qualify_cm if best <= params.qualify_cm else best + params.qualify_slack_cm
    return bounds


ROUNDS = ("horizontal", "sagittal", "top")  # rule 3, in order
Pair = tuple[str, str]  # (horizontal, sagittal) candidate names


@dataclass
class Entrants:
    """Every candidate, the bounds that qualified them (rule 1) and the qualified names."""

    everyone: list[Entrant]
    bounds: dict[str, float]

    @classmethod
    def enter(cls, horizontal: Sequence[Entrant], sagittal: Sequence[Entrant], params: SelectParams) -> Entrants:
        everyone = [*horizontal, *sagittal]
        names = [c.name for c in everyone]
        if len(set(names)) != len(names):
            raise ValueError("candidates: every candidate needs its own name")
        return cls(everyone, qualification_bounds(everyone, params))

    def qualified(self, plane: str) -> list[Entrant]:
        return [c for c in self.everyone if c.plane == plane and c.own_error_cm <= self.bounds[c.plane]]

    @property
    def own(self) -> dict[str, float]:
        return {c.name: c.own_error_cm for c in self.everyone}

    def round_marks(self, top: int) -> list[float]:
        """Where each round starts and ends on the selection's bar, in proportion to the
        pairs each may score."""
        n_h, n_s = len(self.qualified("horizontal")), len(self.qualified("sagittal"))
        sizes = [n_h, n_s, min(top, n_h) * min(top, n_s)]
        return [float(m) for m in np.cumsum([0, *sizes]) / sum(sizes)]

    def records(self) -> list[dict[str, Any]]:
        return [{"name": c.name, "plane": c.plane, "own_error_cm": c.own_error_cm, "own_home_cm": c.own_home_cm, "qualified": c.own_error_cm <= self.bounds[c.plane], **c.meta} for c in self.everyone]


def round_pairs(name: str, entrants: Entrants, asked: dict[str, list[Pair]], scores: dict[Pair, PairScore], top: int) -> list[Pair]:
    """The pairs round ``name`` asks for (rule 3), from the pairs the rounds before it
    asked (``asked``) and their scores."""
    if name == "horizontal":
        anchor = min(entrants.qualified("sagittal"), key=lambda c: (c.own_error_cm, c.name))
        return [(h.name, anchor.name) for h in entrants.qualified("horizontal")]
    ranked = {r: _ranked([scores[p] for p in pairs], entrants.own) for r, pairs in asked.items()}
    if name == "sagittal":
        best_h = ranked["horizontal"][0].horizontal
        return [(best_h, s.name) for s in entrants.qualified("sagittal")]
    top_h = [p.horizontal for p in ranked["horizontal"][:top]]
    top_s = [p.sagittal for p in ranked["sagittal"][:top]]
    return [(h, s) for h in top_h for s in top_s]


def round_message(name: str, pairs: Sequence[Pair]) -> str:
    if name == "horizontal":
        return f"selection: {len(pairs)} horizontal candidates beside {pairs[0][1]}"
    if name == "sagittal":
        return f"selection: {len(pairs)} sagittal candidates beside {pairs[0][0]}"
    return f"selection: the top {len(dict.fromkeys(h for h, _ in pairs))} x {len(dict.fromkeys(s for _, s in pairs))} pairs"


def unscored(pairs: Sequence[Pair], scores: dict[Pair, PairScore]) -> list[Pair]:
    """The pairs not scored yet, each once, in order: a pair scored once is never rescored."""
    return [p for p in dict.fromkeys(pairs) if p not in scores]


def pair_score(pair: Pair, errors: dict[str, np.ndarray], round_name: str) -> PairScore:
    """A pair's validation score from its target errors on each validation set (rule 2)."""
    return PairScore(pair[0], pair[1], {n: float(np.mean(e)) for n, e in errors.items()}, {n: float(np.std(e)) for n, e in errors.items()}, round_name)


class PairScorer:
    """Validation scores of pairs, batched: all the searches of a round run in one
    ``run_searches`` per validation set, shared over the cores; each pair is scored once."""

    def __init__(self, params: SelectParams, reporter: Reporter | None = None):
        refuse_test_sets(params.validation_sets)
        self.params = params
        self.reporter = reporter or Reporter()
        body = body_of(params.arm)
        self.sims = {s: Simulators.build(body, ReachingTask.from_params(TaskParams(target_set=s), body)) for s in params.validation_sets}
        self.scores: dict[Pair, PairScore] = {}
        self.searches = 0
        self.wall_s = 0.0

    def close(self) -> None:
        for sims in self.sims.values():
            sims.close()

    def score(self, pairs: Sequence[tuple[Candidate, Candidate]], round_name: str, reporter: Reporter | None = None) -> list[PairScore]:
        """Score the pairs not scored yet; return every asked pair's score."""
        reporter = reporter or self.reporter
        by_pair = {(h.name, s.name): (h, s) for h, s in pairs}
        todo = [by_pair[p] for p in unscored(list(by_pair), self.scores)]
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
            self.scores[(h.name, s.name)] = pair_score((h.name, s.name), {name: per_set[name][i].target_error_cm for name in self.sims}, round_name)
        return [self.scores[(h.name, s.name)] for h, s in pairs]


def _ranked(scores: Sequence[PairScore], own: dict[str, float]) -> list[PairScore]:
    """Best first by rule 4: V, then (to within TIE_CM) the own-plane errors, then names."""
    ordered = sorted(scores, key=lambda p: (p.score, own[p.horizontal] + own[p.sagittal], p.horizontal, p.sagittal))
    if not ordered:
        return ordered
    best = ordered[0].score
    tied = [p for p in ordered if p.score - best < TIE_CM]
    return sorted(tied, key=lambda p: (own[p.horizontal] + own[p.sagittal], p.horizontal, p.sagittal)) + [p for p in ordered if p.score - best >= TIE_CM]


def selection_result(entrants: Entrants, pairs: list[PairScore], params: SelectParams, searches: int, search_wall_s: float) -> SelectionResult:
    """The winner among every pair scored (rule 4), with the record of how it was found."""
    winner = _ranked(pairs, entrants.own)[0]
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
    return SelectionResult(entrants.records(), pairs, (winner.horizontal, winner.sagittal), entrants.bounds, rule, searches, search_wall_s)


def select_pair(horizontal: Sequence[Candidate], sagittal: Sequence[Candidate], params: SelectParams, reporter: Reporter | None = None) -> SelectionResult:
    """Choose a (horizontal, sagittal) pair of repertories by the rule of this module, every
    round's searches batched on this machine's cores."""
    refuse_test_sets(params.validation_sets)
    reporter = reporter or Reporter()
    entrants = Entrants.enter(horizontal, sagittal, params)
    by_name = {c.name: c for c in [*horizontal, *sagittal]}
    marks = entrants.round_marks(params.top)
    scorer = PairScorer(params, reporter)
    asked: dict[str, list[Pair]] = {}
    try:
        for i, name in enumerate(ROUNDS):
            pairs = round_pairs(name, entrants, asked, scorer.scores, params.top)
            reporter(marks[i], round_message(name, pairs))
            scorer.score([(by_name[h], by_name[s]) for h, s in pairs], name, reporter.sub(marks[i], marks[i + 1]))
            asked[name] = pairs
    finally:
        scorer.close()
    result = selection_result(entrants, list(scorer.scores.values()), params, scorer.searches, scorer.wall_s)
    reporter(1.0, f"selection: {result.chosen[0]} + {result.chosen[1]}, validation {result.winner.score:.3f} cm")
    return result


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
