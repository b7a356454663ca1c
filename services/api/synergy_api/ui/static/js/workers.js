// The live workers under the jobs list (GET /workers): who serves which queue and what
// each runs. A queue nobody serves is named, since its jobs will only wait.

import { request, queued } from "./api.js";
import { el } from "./dom.js";

const QUEUES = ["train", "compute"];
const body = document.getElementById("workers");
let last = "";

function row(w) {
  const running = w.running_jobs.length
    ? w.running_jobs.map((id) => el("a", { href: `/ui/jobs/${id}` }, el("code", { class: "id", text: id.slice(0, 8) })))
    : [el("span", { class: "muted", text: "idle" })];
  return el("tr", { class: "worker", dataset: { name: w.name } },
    el("td", {}, el("code", { text: w.name }), " ", el("span", { class: "muted", text: `pid ${w.pid}` })),
    el("td", { class: "queues", text: w.queues.join(", ") }),
    el("td", { text: String(w.concurrency) }),
    el("td", { class: "running" }, ...running),
    el("td", { class: "muted", text: new Date(w.last_beat).toLocaleTimeString() }));
}

function render(list) {
  const served = new Set(list.items.flatMap((w) => w.queues));
  const out = list.items.map(row);
  const idle = QUEUES.filter((q) => !served.has(q));
  if (idle.length) {
    const text = list.items.length ? `no live worker on queue ${idle.join(", ")}: its jobs wait` : "no live worker: queued jobs wait until one starts (synergy worker)";
    out.push(el("tr", { class: "unserved" }, el("td", { colspan: "5", class: "error", text })));
  }
  body.replaceChildren(...out);
}

// Each answer differs from the last (every beat moves last_beat), so compare what is shown.
export async function pollWorkers() {
  const { data } = await queued(() => request("/workers"));
  const shown = JSON.stringify(data.items.map((w) => [w.name, w.queues, w.concurrency, w.running_jobs, w.last_beat]));
  if (shown !== last) {
    last = shown;
    render(data);
  }
}
