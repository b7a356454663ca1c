// One stored body (GET /bodies/{id}), read-only: what the service's check found of it
// (its control kind, the actuators in action order, its joints and home pose, the
// effector and where it starts), and the MJCF it was declared with.

import { getJSON } from "./api.js";
import { el, fmt, snippets } from "./dom.js";

const root = document.getElementById("body");
const id = root.dataset.bodyId;
const $ = (x) => document.getElementById(x);
const kv = (k, v) => el("tr", {}, el("th", { text: k }), el("td", { text: v }));
const point = (p) => `(${p.map((x) => fmt(x)).join(", ")}) m`;

function render(b) {
  document.title = `body ${b.name} · synergy`;
  $("name").textContent = b.name;
  $("control").textContent = b.control;
  $("facts").replaceChildren(
    kv("control", b.control === "signed" ? "signed: torques in [-1, 1]" : "excitation: muscle excitations in [0, 1]"),
    kv("actions", String(b.actuators.length)),
    kv("effector", b.effector),
    kv("bodies in the model", b.n_bodies === null ? "n/a" : String(b.n_bodies)),
    kv("mass", b.mass_kg === null ? "n/a" : `${fmt(b.mass_kg)} kg`),
    kv("timestep", b.timestep === null ? "n/a" : `${fmt(b.timestep)} s`),
    kv("other joints", b.other_joints.length ? b.other_joints.join(", ") : "none"));
  $("start").replaceChildren(kv("home point (q_initial)", point(b.home_point)), kv("uploaded", new Date(b.created_at).toLocaleString()));
  $("actuators").replaceChildren(...b.actuators.map((a) => el("li", { class: "actuator", text: a })));
  $("joints").replaceChildren(...b.joints.map((j, i) => el("tr", { class: "joint" }, el("td", {}, el("code", { text: j })), el("td", { text: fmt(b.home[i]) }))));
  $("mjcf").textContent = b.declaration.mjcf;
  $("snippets").replaceChildren(snippets(`/bodies/${b.id}`));
}

getJSON(`/bodies/${id}`).then(render, (e) => {
  $("notice").hidden = false;
  $("notice").textContent = e.message;
});
