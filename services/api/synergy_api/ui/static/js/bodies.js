// The stored bodies, newest first (GET /bodies), the cursor in the URL. Read-only: a
// body is uploaded with POST /bodies and never changes, so the list is read once.

import { getJSON } from "./api.js";
import { el, snippets } from "./dom.js";

const rows = document.getElementById("rows");

function query() {
  const q = new URLSearchParams({ limit: "50" });
  const cursor = new URL(location.href).searchParams.get("cursor");
  if (cursor) q.set("cursor", cursor);
  return q;
}

function row(b) {
  return el("tr", { class: "body", dataset: { bodyId: b.id } },
    el("td", {}, el("a", { href: `/ui/bodies/${b.id}` }, b.name), " ", el("code", { class: "id", text: b.id.slice(0, 8) })),
    el("td", { text: b.control }),
    el("td", { class: "actuators", text: b.actuators.join(", ") }),
    el("td", { class: "joints", text: b.joints.join(", ") }),
    el("td", { class: "effector", text: b.effector }),
    el("td", { class: "muted", text: new Date(b.created_at).toLocaleString() }));
}

async function show() {
  const q = query();
  document.getElementById("snippets").replaceChildren(snippets(`/bodies?${q}`));
  try {
    const page = await getJSON(`/bodies?${q}`);
    rows.replaceChildren(...(page.items.length ? page.items.map(row) : [el("tr", {}, el("td", { colspan: "6", class: "muted", text: "no bodies uploaded yet" }))]));
    const older = document.getElementById("older");
    older.hidden = !page.next_cursor;
    if (page.next_cursor) older.href = `/ui/bodies?cursor=${page.next_cursor}`;
    document.getElementById("newest").hidden = !q.has("cursor");
  } catch (e) {
    rows.replaceChildren(el("tr", {}, el("td", { colspan: "6", class: "error", text: e.message })));
  }
}

show();
