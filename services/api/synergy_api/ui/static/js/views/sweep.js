// A sweep: the (L_h, L_s) map filling in from its series as cells finish. Cells are
// pending, done or n/a (L' = 0); the colour scale is fixed, so a cell's colour never
// changes as others arrive; the best cell so far is marked; each done cell links to
// its cell job (its CMA-ES answer, errors and hand paths).

import { colour } from "../charts.js";
import { el, fmt, fmtMeanStd, snippets } from "../dom.js";
import { Series } from "../series.js";

export const SCALE_CM = [0, 10]; // fixed: the paper's maps run from ~0.6 to ~10 cm

export class ErrorMap {
  constructor(parent, { jobId, lhValues, lsValues, title, paperCell }) {
    this.lh = lhValues;
    this.ls = lsValues;
    this.cells = new Map();
    this.best = null;
    this.table = el("table", { class: "map", "data-job-id": jobId });
    const head = el("tr", {}, el("th", { class: "corner", text: "L_h \\ L_s" }), ...lsValues.map((v) => el("th", { text: String(v) })));
    const body = lhValues.map((lh) => el("tr", {}, el("th", { text: String(lh) }), ...lsValues.map((ls) => this.cell(lh, ls, paperCell))));
    this.table.append(el("thead", {}, head), el("tbody", {}, body));
    this.summary = el("p", { class: "muted" });
    parent.append(el("div", { class: "mapbox" }, el("h3", { text: title }), this.table, legend(), this.summary, snippets(`/jobs/${jobId}/series`)));
    this.count();
  }

  cell(lh, ls, paperCell) {
    const na = lh + ls === 0;
    const td = el("td", { class: `cell ${na ? "na" : "pending"}`, dataset: { lh: String(lh), ls: String(ls), state: na ? "na" : "pending" }, title: na ? "L' = 0: nothing to search" : "pending" }, na ? "n/a" : "…");
    if (paperCell && paperCell[0] === lh && paperCell[1] === ls) td.classList.add("paper");
    this.cells.set(`${lh},${ls}`, td);
    return td;
  }

  add(points) {
    for (const p of points) {
      const td = this.cells.get(`${p.L_h},${p.L_s}`);
      if (!td || td.dataset.state === "done") continue;
      const m = p.target_error_cm?.mean;
      td.dataset.state = "done";
      td.className = td.className.replace("pending", "done");
      td.style.background = colour(m, ...SCALE_CM);
      td.title = `L_h ${p.L_h}, L_s ${p.L_s}: at the target ${fmtMeanStd(p.target_error_cm)} cm, back home ${fmtMeanStd(p.home_error_cm)} cm`;
      td.dataset.mean = String(m);
      // A chunk job holds many cells' results: the link names this one.
      const href = p.chunk ? `/ui/jobs/${p.job_id}?generalization=${p.generalization_id}` : `/ui/jobs/${p.job_id}`;
      td.replaceChildren(el("a", { href }, fmt(m, 2)));
      if (m !== null && (this.best === null || m < Number(this.best.dataset.mean))) {
        this.best?.classList.remove("best");
        this.best = td;
        td.classList.add("best");
      }
    }
    this.count();
  }

  count() {
    const states = [...this.cells.values()].map((td) => td.dataset.state);
    const done = states.filter((s) => s === "done").length, all = states.filter((s) => s !== "na").length;
    const best = this.best ? `; best so far L_h ${this.best.dataset.lh}, L_s ${this.best.dataset.ls}: ${fmt(Number(this.best.dataset.mean))} cm` : "";
    this.summary.textContent = `${done}/${all} cells done${best}`;
  }
}

function legend() {
  const steps = Array.from({ length: 11 }, (_, i) => SCALE_CM[0] + (i * (SCALE_CM[1] - SCALE_CM[0])) / 10);
  return el("div", { class: "legend" }, "mean error at the target: ", ...steps.map((v) => el("span", { class: "swatch", style: `background:${colour(v, ...SCALE_CM)}`, text: String(v) })), " cm (and above); ★ best cell, dashed: the paper's cell");
}

export function followMap(parent, job, opts = {}) {
  const map = new ErrorMap(parent, { jobId: job.id, lhValues: job.params.lh_values, lsValues: job.params.ls_values, title: opts.title || `${job.params.task?.target_set || ""} targets: mean error (cm)`, paperCell: opts.paperCell });
  const series = new Series(job.id, (fresh) => map.add(fresh));
  return { map, series };
}

export function mount(root, job) {
  root.append(el("h2", { text: "error map" }));
  const { series } = followMap(root, job);
  let status = job.status;
  return {
    async update(j) {
      status = j.status;
      series.follow(() => status);
    },
  };
}
