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
      renderSelection(root, await getJSON(out.url));
    },
  };
}

// Over HTTP a candidate is named by its policy id: shown short, with its steps along the run.
const UUID = /^[0-9a-f]{8}-[0-9a-f]{4}-/;
const label = (c) => (UUID.test(c.name) ? c.name.slice(0, 8) : c.name) + (UUID.test(c.name) && c.steps ? ` @${(c.steps / 1e6).toFixed(c.steps % 1e6 ? 2 : 0)}M` : "");

// The grid (#selection-grid), the chosen pair (#selection-chosen) and the candidates of one
// selection record, into `root`; an experiment page shows one per arm, its ids ending in
// `suffix` ("-original", ...).
export function renderSelection(root, sel, heading = "validation scores (cm)", suffix = "") {
  const plane = (p) => sel.candidates.filter((c) => c.plane === p && c.qualified).map((c) => c.name);
  const rows = plane("horizontal"), cols = plane("sagittal");
  const byName = new Map(sel.candidates.map((c) => [c.name, c]));
  const short = (name) => label(byName.get(name) || { name });
  const score = new Map(sel.pairs.map((p) => [`${p.horizontal}|${p.sagittal}`, p]));
  const chosen = `${sel.chosen.horizontal}|${sel.chosen.sagittal}`;
  const rule = sel.rule;
  root.append(
    el("h2", { text: heading }),
    el("p", { class: "muted", text: `mean target error on ${rule.validation_sets.join(" and ")} at (L_h, L_s) = (${rule.cell.join(", ")}), ${rule.repeats} repeats × 8 targets × ${rule.generations} generations; ${sel.searches} searches in ${Math.round(sel.search_wall_s)} s` }),
  );
  const head = el("tr", {}, el("th", { text: "horizontal \\ sagittal" }), ...cols.map((c) => el("th", { text: short(c), title: c })));
  const body = rows.map((h) => el("tr", {}, el("th", { text: short(h), title: h }), ...cols.map((s) => {
    const p = score.get(`${h}|${s}`);
    const key = `${h}|${s}`;
    return el("td", { class: key === chosen ? "chosen" : "", "data-pair": key, title: p ? Object.entries(p.per_set_cm).map(([k, v]) => `${k} ${cm(v)}`).join(", ") : "not searched", text: p ? cm(p.score_cm) + (key === chosen ? " ★" : "") : "" });
  })));
  root.append(el("table", { class: "selection-grid", id: `selection-grid${suffix}` }, el("thead", {}, head), el("tbody", {}, ...body)));
  root.append(el("p", { id: `selection-chosen${suffix}`, text: `chosen: ${short(sel.chosen.horizontal)} + ${short(sel.chosen.sagittal)}`, title: `${sel.chosen.horizontal} + ${sel.chosen.sagittal}` }));
  const cand = el("tbody", {}, ...sel.candidates.map((c) => el("tr", {}, el("td", { text: c.plane }), el("td", { text: label(c), title: c.name }), el("td", { text: cm(c.own_error_cm) }), el("td", { text: cm(c.own_home_cm) }), el("td", { text: c.qualified ? "yes" : "no" }))));
  root.append(
    el("h2", { text: "candidates" }),
    el("p", { class: "muted", text: `qualified: within ${Object.entries(sel.bounds_cm).map(([p, b]) => `${cm(b)} cm (${p})`).join(", ")} on their own targets` }),
    el("table", { class: "kv" }, el("thead", {}, el("tr", {}, ...["plane", "candidate", "own plane (cm)", "home (cm)", "qualified"].map((t) => el("th", { text: t })))), cand),
    snippets(sel.url),
  );
}
