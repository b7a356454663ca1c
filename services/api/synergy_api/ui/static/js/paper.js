// The paper's figures (table 3 and §3.3), fetched once from GET /paper: the API serves
// the one copy (synergy_core.paper) that the report scripts read too.

import { getJSON } from "./api.js";

let answer = null;

// {table3: rows in the shape of an experiment's, combined_cells: {set: [L_h, L_s]}}
export function paperFigures() {
  answer ??= getJSON("/paper")
    .then((p) => ({ ...p, byKey: new Map(p.table3.map((r) => [rowKey(r), r])) }))
    .catch((e) => { answer = null; throw e; }); // asked again on the next update
  return answer;
}

export const rowKey = (r) => [r.target_set, r.method, r.source, r.L_h, r.L_s, r.arm || "original"].join("|");

// The paper's trained policy for a target set: its final errors, the reference line of
// a learning curve.
export function trainedPolicy(p, targetSet) {
  const r = p.table3.find((x) => x.method === "policy" && x.source === targetSet && x.target_set === targetSet);
  return r ? { target: r.target_error_cm.mean, home: r.initial_error_cm.mean } : null;
}
