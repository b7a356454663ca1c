// A select job: the validation scores of the pairs it searched as a grid (horizontal
// candidates down, sagittal across; blank where a pair was never searched), the chosen pair
// marked, and every candidate's own-plane error with whether it qualified.

import { getJSON } from "../api.js";
import { el, isNum, snippets } from "../dom.js";

// cm to the third decimal, as the tables print them (and as the tie rule reads them).
const cm = (v) => (isNum(v) ? v.toFixed(3) : "n/a");

export function mount(root) {
  let shown = false;
  return {
    async update(job) {
      const out = job.outputs.find((o) => o.type === "selection");
      if (!out || shown) return;
      shown = true;
      render(root, await getJSON(out.url));
    },
  };
}

function render(root, sel) {
  const plane = (p) => sel.candidates.filter((c) => c.plane === p && c.qualified).map((c) => c.name);
  const rows = plane("horizontal"), cols = plane("sagittal");
  const score = new Map(sel.pairs.map((p) => [`${p.horizontal}|${p.sagittal}`, p]));
  const chosen = `${sel.chosen.horizontal}|${sel.chosen.sagittal}`;
  const rule = sel.rule;
  root.append(
    el("h2", { text: "validation scores (cm)" }),
    el("p", { class: "muted", text: `mean target error on ${rule.validation_sets.join(" and ")} at (L_h, L_s) = (${rule.cell.join(", ")}), ${rule.repeats} repeats × 8 targets × ${rule.generations} generations; ${sel.searches} searches in ${Math.round(sel.search_wall_s)} s` }),
  );
  const head = el("tr", {}, el("th", { text: "horizontal \\ sagittal" }), ...cols.map((c) => el("th", { text: c })));
  const body = rows.map((h) => el("tr", {}, el("th", { text: h }), ...cols.map((s) => {
    const p = score.get(`${h}|${s}`);
    const key = `${h}|${s}`;
    return el("td", { class: key === chosen ? "chosen" : "", "data-pair": key, title: p ? Object.entries(p.per_set_cm).map(([k, v]) => `${k} ${cm(v)}`).join(", ") : "not searched", text: p ? cm(p.score_cm) + (key === chosen ? " ★" : "") : "" });
  })));
  root.append(el("table", { class: "selection-grid", id: "selection-grid" }, el("thead", {}, head), el("tbody", {}, ...body)));
  root.append(el("p", { id: "selection-chosen", text: `chosen: ${sel.chosen.horizontal} + ${sel.chosen.sagittal}` }));
  const cand = el("tbody", {}, ...sel.candidates.map((c) => el("tr", {}, el("td", { text: c.plane }), el("td", { text: c.name }), el("td", { text: cm(c.own_error_cm) }), el("td", { text: cm(c.own_home_cm) }), el("td", { text: c.qualified ? "yes" : "no" }))));
  root.append(
    el("h2", { text: "candidates" }),
    el("p", { class: "muted", text: `qualified: within ${Object.entries(sel.bounds_cm).map(([p, b]) => `${cm(b)} cm (${p})`).join(", ")} on their own targets` }),
    el("table", { class: "kv" }, el("thead", {}, el("tr", {}, ...["plane", "candidate", "own plane (cm)", "home (cm)", "qualified"].map((t) => el("th", { text: t })))), cand),
    snippets(sel.url),
  );
}
