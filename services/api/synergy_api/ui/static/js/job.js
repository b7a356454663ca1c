// One job: status, progress and message by long-poll (one `?wait=` in flight, with
// If-None-Match), parameters, metrics, error and attempts, Cancel, children, outputs, and
// the view of its kind. Once the job has finished: one more plain fetch, then no polling.

import { ApiError, get, request, sleep, whenVisible } from "./api.js";
import { FINISHED, badge, download, duration, el, fmt, progressCell, snippets } from "./dom.js";

const WAIT_S = 25;
const root = document.getElementById("job");
const id = root.dataset.jobId;
const VIEWS = { train: "train", extract: "extract", select: "select", generalize: "generalize", sweep_cell: "generalize", sweep_chunk: "generalize", sweep: "sweep", experiment: "experiment" };
let view = null;
let outputsShown = null;

const $ = (x) => document.getElementById(x);

function notice(text) {
  const n = $("notice");
  n.textContent = text;
  n.hidden = !text;
}

function renderHead(job) {
  root.dataset.status = job.status;
  document.title = `${job.kind} ${job.id.slice(0, 8)} · ${job.status} · synergy`;
  $("kind").textContent = job.role ? `${job.kind} (${job.role})` : job.kind;
  $("badge").replaceWith(Object.assign(badge(job.status), { id: "badge" }));
  $("progress").value = job.progress;
  $("percent").textContent = `${Math.round(job.progress * 100)}%`;
  $("message").textContent = job.message;
  $("cancel").hidden = FINISHED.includes(job.status);
  $("parent").replaceChildren(...(job.parent ? ["child of ", el("a", { href: `/ui/jobs/${job.parent.id}` }, job.parent.id.slice(0, 8))] : []));
  $("times").textContent = `attempts ${job.attempts} · created ${new Date(job.created_at).toLocaleString()} · ran ${duration(job)}`;
  const err = $("error");
  err.hidden = !job.error;
  err.textContent = job.error ? `error (attempt ${job.attempts}): ${job.error}` : "";
  $("params").textContent = JSON.stringify(job.params, null, 2);
  const metrics = Object.entries(job.metrics || {});
  $("metrics").replaceChildren(...(metrics.length ? metrics.map(([k, v]) => el("tr", {}, el("th", { text: k }), el("td", { text: typeof v === "number" || v === null ? fmt(v) : String(v) })))
    : [el("tr", {}, el("td", { class: "muted", text: "none yet" }))]));
  $("children-box").hidden = !job.children.length;
  $("children").replaceChildren(...job.children.map((c) => el("tr", { class: "job child", dataset: { jobId: c.id, status: c.status } },
    el("td", {}, el("a", { href: `/ui/jobs/${c.id}` }, c.role || c.id.slice(0, 8))), el("td", { text: c.kind }), el("td", {}, badge(c.status)), el("td", {}, progressCell(c.progress)))));
  renderOutputs(job);
}

function renderOutputs(job) {
  const key = job.outputs.map((o) => o.id).join();
  if (key === outputsShown) return;
  outputsShown = key;
  $("outputs").replaceChildren(...(job.outputs.length ? job.outputs.map((o) => el("li", {}, `${o.type} `, el("a", { href: o.url, target: "_blank" }, o.url)))
    : [el("li", { class: "muted", text: "none yet" })]));
  const list = $("downloads");
  list.replaceChildren();
  download(list, "job (json)", `/jobs/${job.id}`, `job-${job.id}.json`);
  download(list, "series (json)", `/jobs/${job.id}/series`, `series-${job.id}.json`);
  for (const o of job.outputs) {
    download(list, `${o.type} (json)`, o.url, `${o.type}-${o.id}.json`);
    if (o.type === "policy") download(list, "policy (zip, stable-baselines3)", `${o.url}/download`, `policy-${o.id}.zip`);
  }
  $("snippets").replaceChildren(snippets(`/jobs/${job.id}`));
}

$("cancel").addEventListener("click", async () => {
  try {
    await request(`/jobs/${id}/cancel`, { method: "POST" });
    notice("cancel requested");
  } catch (e) {
    notice(e instanceof ApiError && e.status === 409 ? `cannot cancel: ${e.message}` : e.message);
  }
});

async function show(job) {
  renderHead(job);
  if (!view && VIEWS[job.kind]) {
    const mod = await import(`./views/${VIEWS[job.kind]}.js`);
    view = mod.mount($("view"), job);
  }
  if (view) await view.update(job);
}

async function follow() {
  let job;
  try {
    const first = await get(`/jobs/${id}`, { conditional: true });
    job = first.data;
  } catch (e) {
    notice(e.message);
    return;
  }
  await show(job);
  while (!FINISHED.includes(job.status)) {
    await whenVisible();
    // Waits for a change from what the page shows (the ETag of its last read).
    const r = await request(`/jobs/${id}?wait=${WAIT_S}`, { conditional: true, tagKey: `/jobs/${id}` });
    if (r.changed) {
      job = r.data;
      await show(job);
    }
  }
  await sleep(500);
  job = (await get(`/jobs/${id}`)).data; // the final state, outputs included; then stop
  await show(job);
  if (view && view.finish) await view.finish(job);
}

follow();
