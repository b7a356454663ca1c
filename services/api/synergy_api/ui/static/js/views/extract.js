// An extract job: R² against L (the first L reaching the paper's 0.95 marked), and for
// the chosen L its synergies W (joints x time, positive minus negative part) and H.

import { getJSON } from "../api.js";
import { heatmap, lineChart } from "../charts.js";
import { download, el, fmt, snippets } from "../dom.js";

const R2_GOAL = 0.95; // the paper: 4 or more synergies give R² > 0.95
const JOINTS = 7, STEPS = 100;

// W's column of one synergy as joints x time: rows t*7+m hold a+(t, m), 700 + t*7+m a-(t, m).
export function waveform(column) {
  return Array.from({ length: JOINTS }, (_, m) => Array.from({ length: STEPS }, (_, t) => column[t * JOINTS + m] - column[JOINTS * STEPS + t * JOINTS + m]));
}

export function mount(root) {
  let shown = false;
  return {
    async update(job) {
      const out = job.outputs.find((o) => o.type === "synergy_set");
      if (!out || shown) return;
      shown = true;
      const syn = await getJSON(out.url);
      render(root, syn);
    },
  };
}

function render(root, syn) {
  const curve = syn.r2_curve;
  const chosen = (curve.findIndex((r) => r >= R2_GOAL) + 1) || curve.length;
  root.append(el("h2", { text: "synergies" }));
  const box = el("div", { class: "charts" });
  root.append(box);
  const r2 = lineChart(box, {
    title: "R² against the number of synergies L", xLabel: "L", yLabel: "R²",
    series: [{ label: "R²" }], refs: [{ label: `R² = ${R2_GOAL} (the paper's criterion)`, value: R2_GOAL }],
    marks: [{ label: `chosen L = ${chosen}`, x: chosen }],
  });
  r2.set(curve.map((_, i) => i + 1), [curve]);
  const picker = el("p", {}, "L: ", ...curve.map((v, i) => el("button", { type: "button", class: "pick", "data-l": String(i + 1), onclick: () => showL(i + 1) }, String(i + 1))));
  const detail = el("div", { class: "synergy-detail" });
  root.append(el("p", { class: "muted", text: `chosen L = ${chosen}: the first with R² ≥ ${R2_GOAL} (R² ${fmt(curve[chosen - 1])})` }), picker, detail);
  const showL = (L) => {
    const s = syn.synergies[String(L)];
    detail.replaceChildren(el("h3", { text: `L = ${L}, R² ${fmt(s.r2)}` }));
    const grid = el("div", { class: "heatgrid" });
    detail.append(grid);
    for (let k = 0; k < L; k++) heatmap(grid, { title: `W, synergy ${k + 1}`, matrix: waveform(s.W.map((row) => row[k])), rowLabel: "joints 1–7", colLabel: "time 0–99", diverging: true, cell: 3 });
    heatmap(detail, { title: "H (activation per target)", matrix: s.H, rowLabel: `synergies 1–${L}`, colLabel: "targets", cell: 22 });
    const list = el("ul", { class: "downloads" });
    for (const m of ["W", "H"]) for (const f of ["npy", "csv"]) download(list, `${m} (L=${L}, ${f})`, `${syn.url}?format=${f}&matrix=${m}&n=${L}`, `${m}${L}-${syn.id}.${f}`);
    download(list, "X (npy)", `${syn.url}?format=npy&matrix=X`, `X-${syn.id}.npy`);
    detail.append(el("h3", { text: "downloads" }), list, snippets(`${syn.url}?n=${L}`));
  };
  showL(chosen);
}
