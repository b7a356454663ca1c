// Charts: uPlot (vendored, loaded by the job page as a classic script) for curves, a
// canvas for heatmaps, SVG for hand paths. Missing values stay gaps, never zeros.

import { el, fmt, isNum } from "./dom.js";

const COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"];

// A line chart: x plus named series; `refs` draws horizontal dashed reference lines
// ({label, value, colour}); `marks` vertical ones ({label, x}).
export function lineChart(parent, { title, xLabel, yLabel, series, refs = [], marks = [], width = 560, height = 260 }) {
  const box = el("div", { class: "chart" }, el("h3", { text: title }));
  parent.append(box);
  const opts = {
    width, height,
    scales: { x: { time: false }, y: { range: (u, lo, hi) => rangeWith(lo, hi, refs.map((r) => r.value)) } },
    axes: [{ label: xLabel }, { label: yLabel }],
    series: [{ label: xLabel }, ...series.map((s, i) => ({ label: s.label, stroke: s.colour || COLOURS[i % COLOURS.length], width: 1.5, spanGaps: true, points: { show: true, size: 5 } }))],
    hooks: { draw: [(u) => drawRefs(u, refs, marks)] },
  };
  const plot = new window.uPlot(opts, [[], ...series.map(() => [])], box);
  if (refs.length) box.append(el("p", { class: "muted small", text: refs.map((r) => `dashed: ${r.label}`).join("; ") }));
  return {
    set(xs, ys) {
      plot.setData([xs, ...ys.map((col) => col.map((v) => (isNum(v) ? v : null)))]);
    },
  };
}

// The data's range widened to show every reference line, with a margin.
function rangeWith(lo, hi, extra) {
  const vals = [lo, hi, ...extra].filter(isNum);
  if (!vals.length) return [0, 1];
  let a = Math.min(...vals), b = Math.max(...vals);
  if (a === b) [a, b] = [a - 0.5, b + 0.5];
  const pad = (b - a) * 0.05;
  return [a - pad, b + pad];
}

function drawRefs(u, refs, marks) {
  const ctx = u.ctx;
  ctx.save();
  ctx.setLineDash([6, 4]);
  ctx.lineWidth = 1.5;
  for (const r of refs) {
    if (!isNum(r.value)) continue;
    const y = u.valToPos(r.value, "y", true);
    ctx.strokeStyle = r.colour || "#555";
    ctx.beginPath();
    ctx.moveTo(u.bbox.left, y);
    ctx.lineTo(u.bbox.left + u.bbox.width, y);
    ctx.stroke();
  }
  for (const m of marks) {
    const x = u.valToPos(m.x, "x", true);
    ctx.strokeStyle = m.colour || "#d62728";
    ctx.beginPath();
    ctx.moveTo(x, u.bbox.top);
    ctx.lineTo(x, u.bbox.top + u.bbox.height);
    ctx.stroke();
    ctx.fillStyle = ctx.strokeStyle;
    ctx.fillText(m.label, x + 4, u.bbox.top + 12);
  }
  ctx.restore();
}

// Diverging (signed) or sequential colour for v in [lo, hi].
export function colour(v, lo, hi, diverging = false) {
  if (!isNum(v)) return "#ddd";
  const t = Math.min(1, Math.max(0, (v - lo) / (hi - lo || 1)));
  if (diverging) {
    const a = Math.abs(2 * t - 1);
    return t >= 0.5 ? `rgb(${255},${Math.round(255 * (1 - a))},${Math.round(255 * (1 - a))})` : `rgb(${Math.round(255 * (1 - a))},${Math.round(255 * (1 - a))},255)`;
  }
  // light yellow (good, small errors) to dark purple (large)
  const stops = [[255, 255, 204], [253, 141, 60], [189, 0, 38], [63, 0, 90]];
  const s = t * (stops.length - 1), i = Math.min(stops.length - 2, Math.floor(s)), f = s - i;
  const c = stops[i].map((x, k) => Math.round(x + (stops[i + 1][k] - x) * f));
  return `rgb(${c.join(",")})`;
}

// A heatmap of a rows x cols matrix on a canvas, one cell per value.
export function heatmap(parent, { title, matrix, rowLabel, colLabel, diverging = false, cell = 4 }) {
  const rows = matrix.length, cols = matrix[0]?.length || 0;
  const flat = matrix.flat().filter(isNum);
  let lo = Math.min(...flat), hi = Math.max(...flat);
  if (diverging) hi = Math.max(Math.abs(lo), Math.abs(hi)), lo = -hi;
  const canvas = el("canvas", { width: String(cols * cell), height: String(rows * cell), class: "heat" });
  const ctx = canvas.getContext("2d");
  matrix.forEach((row, i) => row.forEach((v, j) => {
    ctx.fillStyle = colour(v, lo, hi, diverging);
    ctx.fillRect(j * cell, i * cell, cell, cell);
  }));
  parent.append(el("figure", { class: "heatbox" }, canvas, el("figcaption", { text: `${title} — rows: ${rowLabel}, columns: ${colLabel}; ${fmt(lo)} … ${fmt(hi)}` })));
}

// Hand paths (N x T x 3, metres) and targets (N x 3) as three 2-D projections.
export function projections(parent, paths, targets) {
  const views = [["x", "y", 0, 1], ["x", "z", 0, 2], ["y", "z", 1, 2]];
  const all = [...paths.flat(), ...targets];
  const box = el("div", { class: "projections" });
  for (const [a, b, i, j] of views) {
    const xs = all.map((p) => p[i]), ys = all.map((p) => p[j]);
    const [x0, x1, y0, y1] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
    const span = Math.max(x1 - x0, y1 - y0, 1e-6) * 1.1;
    const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2, S = 220;
    const px = (v) => ((v - cx) / span + 0.5) * S, py = (v) => (0.5 - (v - cy) / span) * S;
    const svg = document.createElementNS("http://www.w3.org/2000/svg", "svg");
    svg.setAttribute("viewBox", `0 0 ${S} ${S}`);
    svg.setAttribute("width", S);
    svg.setAttribute("height", S);
    svg.classList.add("proj");
    paths.forEach((path, n) => {
      const line = document.createElementNS(svg.namespaceURI, "polyline");
      line.setAttribute("points", path.map((p) => `${px(p[i]).toFixed(1)},${py(p[j]).toFixed(1)}`).join(" "));
      line.setAttribute("stroke", COLOURS[n % COLOURS.length]);
      line.setAttribute("fill", "none");
      svg.append(line);
    });
    targets.forEach((t) => {
      const c = document.createElementNS(svg.namespaceURI, "circle");
      Object.entries({ cx: px(t[i]), cy: py(t[j]), r: 4, fill: "none", stroke: "#000" }).forEach(([k, v]) => c.setAttribute(k, v));
      svg.append(c);
    });
    box.append(el("figure", {}, svg, el("figcaption", { text: `${a}–${b} (targets: circles)` })));
  }
  parent.append(box);
}
