// A generalize job (or one sweep cell, or one cell of a chunk job's): the CMA-ES curve
// live from its series, then the errors per target and the hand paths as three
// projections with the targets.

import { getJSON } from "../api.js";
import { lineChart, projections } from "../charts.js";
import { el, fmt, isNum } from "../dom.js";
import { Series } from "../series.js";

const mean = (xs) => (xs.filter(isNum).length ? xs.filter(isNum).reduce((a, b) => a + b, 0) / xs.filter(isNum).length : null);

export function mount(root, job) {
  root.append(el("h2", { text: "CMA-ES" }));
  const box = el("div", { class: "charts" });
  root.append(box);
  const fit = lineChart(box, { title: "fitness G (mean over searches)", xLabel: "generation", yLabel: "G", series: [{ label: "best sample" }, { label: "population mean" }] });
  const err = lineChart(box, { title: "best sample's error at the target (cm)", xLabel: "generation", yLabel: "cm", series: [{ label: "error" }] });
  const result = el("div");
  root.append(result);
  const series = new Series(job.id, (_, all) => {
    const xs = all.map((p) => p.generation);
    fit.set(xs, [all.map((p) => p.best), all.map((p) => p.mean)]);
    err.set(xs, [all.map((p) => p.error_cm)]);
  });
  let status = job.status, shown = false;
  return {
    async update(j) {
      status = j.status;
      if (j.kind === "generalize") series.follow(() => status);
      const want = new URLSearchParams(location.search).get("generalization"); // one cell of a chunk job
      const out = j.outputs.find((o) => o.type === "generalization" && (!want || o.id === want));
      if (out && !shown) {
        shown = true;
        render(result, await getJSON(out.url));
      }
    },
  };
}

function render(root, g) {
  const targets = g.targets;
  const t = g.target_error_cm, h = g.home_error_cm; // repeats x targets
  const rows = targets.map((_, n) => el("tr", {}, el("td", { text: String(n + 1) }), el("td", { text: fmt(mean(t.map((r) => r[n]))) }), el("td", { text: fmt(mean(h.map((r) => r[n]))) })));
  root.append(el("h2", { text: `errors per target (L = ${g.n_synergies.join(" + ")}, mean over ${t.length} repeats)` }),
    el("table", { class: "kv errors" }, el("thead", {}, el("tr", {}, el("th", { text: "target" }), el("th", { text: "at the target (cm)" }), el("th", { text: "back home (cm)" }))), el("tbody", {}, rows)),
    el("h2", { text: "hand paths (first repeat)" }));
  projections(root, g.hand[0], targets);
}
