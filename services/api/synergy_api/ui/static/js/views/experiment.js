// An experiment: its stages (from its series) with their children's statuses, each arm's
// selection among candidates once chosen (when it selects), table 3 beside the paper's with
// a difference column, the error maps of its sweeps filling in while they run, and the
// figure gallery once it has finished.

import { getJSON } from "../api.js";
import { el, figure, fmt, fmtMeanStd, isNum, snippets } from "../dom.js";
import { paperFigures, rowKey } from "../paper.js";
import { Series } from "../series.js";
import { renderSelection } from "./select.js";
import { followMap } from "./sweep.js";

const COLUMNS = ["target set", "method", "source", "L_h", "L_s", "arm", "ours: at the target", "paper", "difference", "ours: back home", "paper", "difference"];

export function mount(root, job) {
  const stages = el("ol", { class: "stages" });
  const table = el("table", { class: "table3", "data-testid": "table3" });
  const tableNote = el("p", { class: "muted" });
  const waiting = el("p", { class: "muted", text: "the maps fill in here once the sweep stage has started" });
  const maps = el("div", { class: "maps" }, waiting);
  const gallery = el("div", { class: "gallery" });
  const selections = el("div", { class: "selections", id: "selections" });
  root.append(el("h2", { text: "stages" }), stages, selections, el("h2", { text: "table 3" }), tableNote, table,
    el("h2", { text: "error maps" }), maps, el("h2", { text: "figures" }), gallery);
  let current = job, points = [], tableFor = null, galleryDone = false;
  const sweeps = new Map(); // child id -> {series, status}
  const chosen = new Set(); // select children shown
  paperFigures().then((paper) => { if (tableFor === null) renderTable(table, tableNote, paper, null); }, () => {});

  const drawStages = () => {
    const byId = new Map(current.children.map((c) => [c.id, c]));
    stages.replaceChildren(...points.map((p) => {
      const kids = (p.children || []).map((k) => byId.get(k.job_id)).filter(Boolean);
      const counts = {};
      for (const k of kids) counts[k.status] = (counts[k.status] || 0) + 1;
      const text = Object.entries(counts).map(([s, n]) => `${n} ${s}`).join(", ");
      return el("li", { dataset: { stage: p.stage } }, el("strong", { text: p.stage }), ` — ${p.message}`, kids.length ? el("span", { class: "muted", text: ` (${text})` }) : null);
    }));
  };
  const series = new Series(job.id, (_, all) => {
    points = all;
    drawStages();
  });

  async function followSweeps(paper) {
    for (const c of current.children) {
      if (!c.role?.startsWith("sweep:")) continue;
      if (!sweeps.has(c.id)) {
        const entry = { status: c.status, series: null };
        sweeps.set(c.id, entry);
        const child = await getJSON(`/jobs/${c.id}`);
        waiting.remove();
        const set = c.role.split(":")[1];
        entry.series = followMap(maps, child, { title: `${set} targets: mean error (cm)`, paperCell: paper.combined_cells[set] }).series;
      }
      const entry = sweeps.get(c.id);
      entry.status = c.status;
      entry.series?.follow(() => entry.status);
    }
  }

  // One grid per arm, once its select child has finished: the candidates' validation scores, the chosen pair marked.
  async function showSelections() {
    for (const c of current.children) {
      if (!c.role?.startsWith("select:") || c.status !== "succeeded" || chosen.has(c.id)) continue;
      chosen.add(c.id);
      const out = (await getJSON(`/jobs/${c.id}`)).outputs.find((o) => o.type === "selection");
      if (!out) continue;
      const arm = c.role.split(":")[1];
      const box = el("section", { class: "selection", dataset: { arm } });
      selections.append(box);
      renderSelection(box, await getJSON(out.url), `${arm} arm: the candidates' validation scores (cm)`, `-${arm}`);
    }
  }

  return {
    async update(j) {
      current = j;
      series.follow(() => current.status);
      drawStages();
      await showSelections();
      const paper = await paperFigures();
      await followSweeps(paper);
      const out = j.outputs.find((o) => o.type === "experiment");
      if (out && tableFor !== out.id) {
        tableFor = out.id;
        const exp = await getJSON(out.url);
        renderTable(table, tableNote, paper, exp);
        if (!galleryDone) {
          galleryDone = true;
          gallery.replaceChildren(...exp.figures.map((f) => figure(f.url, f.name)));
          gallery.append(snippets(out.url));
        }
      }
    },
  };
}

function diff(ours, paper) {
  return isNum(ours?.mean) && isNum(paper?.mean) ? fmt(ours.mean - paper.mean) : "n/a";
}

// Our rows once the experiment has finished (the paper's beside each), else the paper's
// rows with ours pending.
function renderTable(table, note, figures, exp) {
  const head = el("thead", {}, el("tr", {}, ...COLUMNS.map((c) => el("th", { text: c }))));
  const rows = (exp ? exp.rows : figures.table3).map((r) => {
    const paper = figures.byKey.get(rowKey(r));
    const ours = exp ? r : null;
    const cell = (col, text) => el("td", { dataset: { col }, text });
    return el("tr", { dataset: { key: rowKey(r) } },
      cell("target_set", r.target_set), cell("method", r.method), cell("source", r.source),
      cell("L_h", r.L_h === null ? "—" : String(r.L_h)), cell("L_s", r.L_s === null ? "—" : String(r.L_s)), cell("arm", r.arm || "original"),
      cell("target", ours ? fmtMeanStd(ours.target_error_cm) : "pending"), cell("paper_target", fmtMeanStd(paper?.target_error_cm)), cell("target_diff", ours ? diff(ours.target_error_cm, paper?.target_error_cm) : "pending"),
      cell("home", ours ? fmtMeanStd(ours.initial_error_cm) : "pending"), cell("paper_home", fmtMeanStd(paper?.initial_error_cm)), cell("home_diff", ours ? diff(ours.initial_error_cm, paper?.initial_error_cm) : "pending"));
  });
  table.replaceChildren(head, el("tbody", {}, rows));
  note.textContent = exp ? `from ${exp.url}; errors in cm, mean ± s.d. over targets; difference = ours − paper` : "the paper's rows; ours appear when the experiment has finished";
}
