// The public JSON API as the pages use it: the key from session storage in the
// Authorization header (never in a URL), If-None-Match polling, a key prompt on 401 and a
// "reconnecting" banner after two failed tries in a row (503, or no answer at all).
// Requests other than the one long-poll go through one queue, so a page holds at most two
// connections to the API however long it stays open.

const KEY = "synergy.apiKey";
const MAX_TAGS = 64;
const tags = new Map(); // url -> {tag, data} of the last 200 answer, for If-None-Match

export class ApiError extends Error {
  constructor(status, message) {
    super(message);
    this.status = status;
  }
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// --- connection trouble -------------------------------------------------------------
let failures = 0;

async function trouble() {
  failures += 1;
  if (failures >= 2) document.getElementById("banner").hidden = false;
  await sleep(Math.min(500 * failures, 5000));
}

function recovered() {
  if (failures) {
    failures = 0;
    document.getElementById("banner").hidden = true;
  }
}

// --- API key ----------------------------------------------------------------------------
let asking = null;

function askForKey(reason) {
  if (!asking) {
    asking = new Promise((resolve) => {
      const dialog = document.getElementById("key-prompt");
      const input = document.getElementById("key-input");
      document.getElementById("key-reason").textContent = reason;
      input.value = "";
      dialog.addEventListener("close", () => {
        const key = input.value.trim();
        if (key) sessionStorage.setItem(KEY, key);
        asking = null;
        resolve();
      }, { once: true });
      dialog.showModal();
    });
  }
  return asking;
}

function headers(json) {
  const h = {};
  const key = sessionStorage.getItem(KEY);
  if (key) h.Authorization = `Bearer ${key}`;
  if (json) h["Content-Type"] = "application/json";
  return h;
}

async function messageOf(r) {
  try {
    const body = await r.json();
    return body.message || JSON.stringify(body.detail);
  } catch {
    return `${r.status} ${r.statusText}`;
  }
}

function remember(url, tag, data) {
  tags.delete(url);
  tags.set(url, { tag, data });
  if (tags.size > MAX_TAGS) tags.delete(tags.keys().next().value);
}

// One request, retried through 401 (after the prompt) and through 502/503/504 or no
// answer. Returns {changed, data} (JSON), {changed, blob} (as: "blob") or, for a 304,
// {changed: false, data} with the data of the last 200. `conditional` requests remember
// the ETag under `tagKey` (default: the URL), so a long-poll can wait on the tag of a
// plain read of the same resource.
export async function request(url, { method = "GET", body, conditional = false, as = "json", tagKey = url } = {}) {
  for (;;) {
    const h = headers(body !== undefined);
    const seen = conditional ? tags.get(tagKey) : undefined;
    if (seen) h["If-None-Match"] = seen.tag;
    let r;
    try {
      r = await fetch(url, { method, headers: h, body: body === undefined ? undefined : JSON.stringify(body), cache: "no-store" });
    } catch {
      await trouble();
      continue;
    }
    if (r.status === 502 || r.status === 503 || r.status === 504) {
      await trouble();
      continue;
    }
    recovered();
    if (r.status === 401) {
      sessionStorage.removeItem(KEY);
      await askForKey(await messageOf(r));
      continue;
    }
    if (r.status === 304 && seen) return { changed: false, data: seen.data };
    if (!r.ok) throw new ApiError(r.status, await messageOf(r));
    if (as === "blob") return { changed: true, blob: await r.blob() };
    const data = await r.json();
    const tag = r.headers.get("ETag");
    if (conditional && tag) remember(tagKey, tag, data);
    return { changed: true, data };
  }
}

// --- the queue: every request but the long-poll, one at a time ------------------------
let tail = Promise.resolve();

export function queued(fn) {
  const run = tail.then(fn, fn);
  tail = run.catch(() => undefined);
  return run;
}

export const get = (url, opts) => queued(() => request(url, opts));
export const getJSON = async (url) => (await get(url)).data;

export function whenVisible() {
  if (document.visibilityState === "visible") return Promise.resolve();
  return new Promise((resolve) => {
    const on = () => {
      if (document.visibilityState === "visible") {
        document.removeEventListener("visibilitychange", on);
        resolve();
      }
    };
    document.addEventListener("visibilitychange", on);
  });
}

export { sleep };
