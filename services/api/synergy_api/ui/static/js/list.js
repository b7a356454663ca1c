// The jobs list: filters and the cursor live in the URL; top-level jobs with their
// children nested under them on request; polled every second with If-None-Match while
// "live" is on and the tab is visible. Rows are rebuilt only when an answer changed.

import { request, queued, sleep, whenVisible } from "./api.js";
import { badge, duration, el, progressCell, snippets } from "./dom.js";
import { pollWorkers } from "./workers.js";

const POLL_MS = 1000;
const WORKERS_EVERY = 3; // rounds: the workers' list changes on a heartbeat, not a request
const PARENTS = ["sweep", "experiment"];
const rows = document.getElementById("rows");
const form = document.getElementById("filters");
const live = document.getElementById("live");
const expanded = new Map(); // parent id -> its children (last answer)
let page = null;

function query() {
  const url = new URL(location.href);
  const q = new URLSearchParams();
  for (const k of ["kind", "status", "parent", "cursor"]) if (url.searchParams.get(k)) q.set(k, url.searchParams.get(k));
  if (!q.has("parent")) q.set("parent", "none");
  q.set("limit", "50");
  return q;
}

function fillForm() {
  const url = new URL(location.href);
  for (const k of ["kind", "status", "parent"]) form.elements[k].value = url.searchParams.get(k) || "";
}

form.addEventListener("change", (e) => {
  if (e.target === live) return;
  const url = new URL(location.href);
  for (const k of ["kind", "status", "parent"]) {
    const v = form.elements[k].value.trim();
    if (v) url.searchParams.set(k, v);
    else url.searchParams.delete(k);
  }
  url.searchParams.delete("cursor");
  history.pushState(null, "", url);
  refresh();
});
form.addEventListener("submit", (e) => e.preventDefault());
window.addEventListener("popstate", () => {
  fillForm();
  refresh();
});

function row(job, child = false) {
  const name = el("a", { href: `/ui/jobs/${job.id}` }, job.kind);
  const cells = [el("td", {}, child ? "↳ " : "", name, " ", el("code", { class: "id", text: job.id.slice(0, 8) }))];
  if (!child && PARENTS.includes(job.kind)) {
    const open = expanded.has(job.id);
    cells[0].append(" ", el("button", { type: "button", class: "kids", "aria-expanded": String(open), onclick: () => toggle(job.id) }, open ? "hide children" : "children"));
  }
  cells.push(el("td", {}, badge(job.status)), el("td", {}, progressCell(job.progress)), el("td", { class: "message", text: job.message }),
    el("td", { text: duration(job) }), el("td", { class: "muted", text: new Date(job.created_at).toLocaleString() }));
  return el("tr", { class: child ? "job child" : "job", dataset: { jobId: job.id, status: job.status } }, cells);
}

function render() {
  const out = [];
  for (const job of page.items) {
    out.push(row(job));
    for (const kid of expanded.get(job.id) || []) out.push(row(kid, true));
  }
  if (!out.length) out.push(el("tr", {}, el("td", { colspan: "6", class: "muted", text: "no jobs match" })));
  rows.replaceChildren(...out);
  const older = document.getElementById("older");
  older.hidden = !page.next_cursor;
  if (page.next_cursor) {
    const url = new URL(location.href);
    url.searchParams.set("cursor", page.next_cursor);
    older.href = url.pathname + url.search;
  }
  document.getElementById("newest").hidden = !new URL(location.href).searchParams.get("cursor");
}

async function toggle(id) {
  if (expanded.has(id)) expanded.delete(id);
  else expanded.set(id, []);
  await poll(true);
}

// One round: the page, then each expanded parent's children, one request after another.
async function poll(force = false) {
  const q = query();
  let changed = force;
  const main = await queued(() => request(`/jobs?${q}`, { conditional: true }));
  if (main.changed || !page) {
    page = main.data;
    changed = true;
  }
  for (const id of [...expanded.keys()]) {
    const kids = await queued(() => request(`/jobs?parent=${id}&limit=200`, { conditional: true }));
    if (kids.changed || force) {
      expanded.set(id, [...kids.data.items].reverse());
      changed = true;
    }
  }
  if (changed) render();
  document.getElementById("updated").textContent = new Date().toLocaleTimeString();
}

let generation = 0;

async function refresh() {
  const mine = ++generation;
  page = null;
  document.getElementById("snippets").replaceChildren(snippets(`/jobs?${query()}`));
  for (let round = 0; mine === generation; round++) {
    try {
      await poll();
    } catch (e) {
      rows.replaceChildren(el("tr", {}, el("td", { colspan: "6", class: "error", text: e.message })));
    }
    if (round % WORKERS_EVERY === 0) await pollWorkers().catch(() => undefined);
    await sleep(POLL_MS);
    await whenVisible();
    while (!live.checked) {
      await sleep(POLL_MS);
      await whenVisible();
    }
  }
}

fillForm();
refresh();
