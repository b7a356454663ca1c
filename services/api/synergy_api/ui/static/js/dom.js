// Small DOM helpers shared by the pages: element building, number formatting (null is
// "n/a", never 0), status badges, durations, copyable curl/Python snippets, downloads.

import { get } from "./api.js";

export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") node.className = v;
    else if (k === "text") node.textContent = v;
    else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else if (k === "dataset") Object.assign(node.dataset, v);
    else node.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) if (c !== null && c !== undefined) node.append(c);
  return node;
}

export const isNum = (v) => typeof v === "number" && Number.isFinite(v);

export function fmt(v, digits = 3) {
  if (!isNum(v)) return "n/a";
  if (Number.isInteger(v) && Math.abs(v) < 1e6) return String(v);
  return Number(v.toPrecision(digits)).toString();
}

export const fmtMeanStd = (ms) => (ms && isNum(ms.mean) ? `${fmt(ms.mean)} ± ${fmt(ms.std, 2)}` : "n/a");

export function fmtBytes(n) {
  if (!isNum(n)) return "n/a";
  if (n < 1024) return `${n} B`;
  if (n < 1024 * 1024) return `${(n / 1024).toFixed(1)} KB`;
  return `${(n / 1024 / 1024).toFixed(1)} MB`;
}

export function duration(job) {
  if (!job.started_at) return "—";
  const end = job.finished_at ? Date.parse(job.finished_at) : Date.now();
  let s = Math.max(0, Math.round((end - Date.parse(job.started_at)) / 1000));
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60);
  s %= 60;
  return h ? `${h} h ${m} min` : m ? `${m} min ${s} s` : `${s} s`;
}

export const badge = (status) => el("span", { class: `badge st-${status}`, text: status });

export function progressCell(p) {
  return el("span", { class: "prog" }, el("progress", { max: "1", value: String(p) }), el("span", { class: "pct", text: `${Math.round(p * 100)}%` }));
}

export const FINISHED = ["succeeded", "failed", "cancelled"];

// A copyable curl and Python snippet for `path` (a JSON resource, or a file to save). They
// send the API key (from SYNERGY_API_KEY) only when the server asks for keys (the page's
// <html data-auth>), so a snippet copied from an open server runs as it is.
export function snippets(path, { file } = {}) {
  const base = location.origin;
  const keyed = document.documentElement.dataset.auth === "required";
  const auth = keyed ? ' -H "Authorization: Bearer $SYNERGY_API_KEY"' : "";
  const curl = file ? `curl -s${auth} '${base}${path}' -o ${file}` : `curl -s${auth} '${base}${path}'`;
  const imports = keyed ? "import os, httpx" : "import httpx";
  const headers = keyed ? `, headers={"Authorization": f"Bearer {os.environ['SYNERGY_API_KEY']}"}` : "";
  const py = file
    ? `${imports}\nr = httpx.get("${base}${path}"${headers})\nopen("${file}", "wb").write(r.content)`
    : `${imports}\ndata = httpx.get("${base}${path}"${headers}).json()`;
  const block = (label, text) =>
    el("div", { class: "snippet" }, el("span", { class: "muted", text: label }), el("pre", { text }),
      el("button", { type: "button", class: "copy", onclick: (e) => copy(text, e.target) }, "copy"));
  return el("div", { class: "snippets", "data-path": path }, block("curl", curl), block("Python", py));
}

async function copy(text, button) {
  try {
    await navigator.clipboard.writeText(text);
    button.textContent = "copied";
  } catch {
    button.textContent = "select and copy";
  }
}

// A download link that fetches with the key (so it works when auth is on), shows the
// size (fetched once when shown, again at each click: a running job's files grow) and
// saves the file under its name.
export function download(list, label, path, file) {
  const size = el("span", { class: "size muted", text: "…" });
  const link = el("a", { href: path, download: file, class: "dl", "data-file": file }, label);
  const fetchBlob = async () => {
    const { blob } = await get(path, { as: "blob" });
    size.textContent = fmtBytes(blob.size);
    return blob;
  };
  link.addEventListener("click", async (e) => {
    e.preventDefault();
    const url = URL.createObjectURL(await fetchBlob());
    const a = el("a", { href: url, download: file });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  });
  list.append(el("li", {}, link, " ", size, " ", el("details", { class: "how" }, el("summary", {}, "curl / Python"), snippets(path, { file }))));
  fetchBlob().catch(() => (size.textContent = "n/a"));
}

// An <img> of an API figure, loaded with the key (img src cannot carry a header).
export function figure(path, caption) {
  const img = el("img", { alt: caption, "data-src": path, loading: "eager" });
  get(path, { as: "blob" }).then(({ blob }) => (img.src = URL.createObjectURL(blob)));
  return el("figure", {}, img, el("figcaption", { text: caption }));
}
