"""The paper's own figures (Kutsuzawa & Hayashibe 2022, table 3 and §3.3), the one copy
every comparison reads: the report scripts, the API's ``GET /paper`` and the dashboard."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .budgets import PAPER_CELLS


@dataclass(frozen=True)
class PaperRow:
    """A row of table 3: errors in cm, mean and s.d. over the targets (None: not reported)."""

    target_set: str
    method: str
    source: str
    L_h: int | None
    L_s: int | None
    arm: str
    target_mean: float
    target_std: float
    home_mean: float | None
    home_std: float | None

    @property
    def key(self) -> tuple[str, str, str, int | None, int | None, str]:
        return self.target_set, self.method, self.source, self.L_h, self.L_s, self.arm

    def as_summary_row(self) -> dict[str, Any]:
        """In the shape of a row of an experiment's summary.json."""
        return {
            "target_set": self.target_set,
            "method": self.method,
            "source": self.source,
            "L_h": self.L_h,
            "L_s": self.L_s,
            "arm": self.arm,
            "target_error_cm": {"mean": self.target_mean, "std": self.target_std},
            "initial_error_cm": {"mean": self.home_mean, "std": self.home_std},
        }


def _row(target_set: str, method: str, source: str, lh: int | None, ls: int | None, arm: str, t: float, ts: float, h: float | None, hs: float | None) -> PaperRow:
    return PaperRow(target_set, method, source, lh, ls, arm, t, ts, h, hs)


TABLE3: tuple[PaperRow, ...] = (
    _row("horizontal", "policy", "horizontal", None, None, "original", 0.781, 0.494, 0.419, 0.110),
    _row("sagittal", "policy", "sagittal", None, None, "original", 0.863, 0.310, 0.890, 0.296),
    _row("frontal", "synergies", "horizontal+sagittal", 5, 4, "original", 0.621, 0.331, 0.411, 0.164),
    _row("frontal", "synergies", "horizontal", 5, 0, "original", 6.49, 4.12, 2.44, 2.06),
    _row("frontal", "synergies", "sagittal", 0, 8, "original", 9.21, 5.07, 0.492, 0.152),
    _row("frontal", "policy", "horizontal", None, None, "original", 9.52, 5.69, 0.618, 0.230),
    _row("frontal", "policy", "sagittal", None, None, "original", 9.46, 5.51, 0.667, 0.210),
    _row("upper", "synergies", "horizontal+sagittal", 5, 5, "original", 0.754, 0.342, 0.957, 0.438),
    _row("upper", "synergies", "horizontal", 8, 0, "original", 3.81, 0.577, 1.69, 0.165),
    _row("upper", "synergies", "sagittal", 0, 6, "original", 9.50, 4.68, 0.943, 0.380),
    _row("upper", "policy", "horizontal", None, None, "original", 4.97, 0.288, 0.483, 0.177),
    _row("upper", "policy", "sagittal", None, None, "original", 9.55, 5.11, 0.861, 0.331),
    # The arm transfer (§3.3): errors at the target only.
    _row("frontal", "synergies", "horizontal+sagittal", 4, 4, "shorter", 0.577, 0.27, None, None),
    _row("frontal", "synergies", "horizontal+sagittal", 4, 4, "longer", 2.192, 1.08, None, None),
)
BY_KEY = {r.key: r for r in TABLE3}
# Each new plane's combined cell (L_h, L_s) in table 3.
COMBINED_CELLS: dict[str, tuple[int, int]] = {s: cells[0] for s, cells in PAPER_CELLS.items()}


def paper_row(target_set: str, method: str, source: str, lh: int | None, ls: int | None, arm: str = "original") -> PaperRow | None:
    """The paper's row for one of ours, if the paper has it."""
    return BY_KEY.get((target_set, method, source, lh, ls, arm))
