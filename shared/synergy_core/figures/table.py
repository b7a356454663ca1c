"""The summary table (paper table 3 layout) as a figure."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ._common import fmt_mean_std, new_figure, renders, to_png

COLUMNS = (
    ("target set", lambda r: r.get("target_set")),
    ("method", lambda r: r.get("method")),
    ("source", lambda r: r.get("source")),
    ("L_h", lambda r: r.get("L_h")),
    ("L_s", lambda r: r.get("L_s")),
    ("error at q_target (cm)", lambda r: fmt_mean_std(r.get("target_error_cm"))),
    ("error at q_initial (cm)", lambda r: fmt_mean_std(r.get("initial_error_cm"))),
)


def _cell(value: Any) -> str:
    return "–" if value is None or value == "" else str(value)


@renders
def table_png(rows: Sequence[Mapping[str, Any]], title: str = "Reaching errors (mean ± s.d. over targets)") -> bytes:
    """Rows of dicts with target_set, method, source, L_h, L_s, target_error_cm and
    initial_error_cm ({"mean", "std"} or a number); missing entries show as '–'."""
    text = [[_cell(get(r)) for _, get in COLUMNS] for r in rows] or [["–"] * len(COLUMNS)]
    widths = [max(len(h), *(len(t[c]) for t in text)) + 3 for c, (h, _) in enumerate(COLUMNS)]
    total = sum(widths)
    row_in, title_in, pad_in = 0.27, 0.55, 0.1
    height = title_in + row_in * (len(text) + 1) + pad_in
    fig = new_figure(max(6.0, 0.075 * total + 0.4), height, layout=None)
    ax = fig.add_axes((0.01, pad_in / height, 0.98, row_in * (len(text) + 1) / height))
    ax.set_axis_off()
    table = ax.table(
        cellText=text,
        colLabels=[h for h, _ in COLUMNS],
        colWidths=[w / total for w in widths],
        bbox=(0, 0, 1, 1),  # type: ignore[arg-type]  # matplotlib's stub: table() takes an (x, y, w, h) tuple too
        cellLoc="center",
    )
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    for (r, _), cell in table.get_celld().items():
        if r == 0:
            cell.set_facecolor("0.85")
            cell.set_text_props(weight="bold")
        elif r % 2 == 0:
            cell.set_facecolor("0.96")
    fig.suptitle(title, y=1 - 0.12 / height, va="top")
    return to_png(fig)
