// The paper's numbers (Kutsuzawa & Hayashibe 2022, table 3 and §3.3; spec §7), in cm:
// [target set, method, source, L_h, L_s, arm, target mean, sd, home mean, sd].
export const TABLE3 = [
  ["horizontal", "policy", "horizontal", null, null, "original", 0.781, 0.494, 0.419, 0.110],
  ["sagittal", "policy", "sagittal", null, null, "original", 0.863, 0.310, 0.890, 0.296],
  ["frontal", "synergies", "horizontal+sagittal", 5, 4, "original", 0.621, 0.331, 0.411, 0.164],
  ["frontal", "synergies", "horizontal", 5, 0, "original", 6.49, 4.12, 2.44, 2.06],
  ["frontal", "synergies", "sagittal", 0, 8, "original", 9.21, 5.07, 0.492, 0.152],
  ["frontal", "policy", "horizontal", null, null, "original", 9.52, 5.69, 0.618, 0.230],
  ["frontal", "policy", "sagittal", null, null, "original", 9.46, 5.51, 0.667, 0.210],
  ["upper", "synergies", "horizontal+sagittal", 5, 5, "original", 0.754, 0.342, 0.957, 0.438],
  ["upper", "synergies", "horizontal", 8, 0, "original", 3.81, 0.577, 1.69, 0.165],
  ["upper", "synergies", "sagittal", 0, 6, "original", 9.50, 4.68, 0.943, 0.380],
  ["upper", "policy", "horizontal", null, null, "original", 4.97, 0.288, 0.483, 0.177],
  ["upper", "policy", "sagittal", null, null, "original", 9.55, 5.11, 0.861, 0.331],
  ["frontal", "synergies", "horizontal+sagittal", 4, 4, "shorter", 0.577, 0.27, null, null],
  ["frontal", "synergies", "horizontal+sagittal", 4, 4, "longer", 2.192, 1.08, null, null],
].map(([target_set, method, source, L_h, L_s, arm, t, ts, h, hs]) => ({
  target_set, method, source, L_h, L_s, arm,
  target_error_cm: { mean: t, std: ts }, initial_error_cm: { mean: h, std: hs },
}));

export const rowKey = (r) => [r.target_set, r.method, r.source, r.L_h, r.L_s, r.arm || "original"].join("|");

// The trained policies' final errors in the paper, the reference for learning curves.
export const TRAINED = Object.fromEntries(TABLE3.filter((r) => r.method === "policy" && r.source === r.target_set)
  .map((r) => [r.target_set, { target: r.target_error_cm.mean, home: r.initial_error_cm.mean }]));

// The paper's cells of each new target set (table 3's synergy rows).
export const PAPER_CELLS = { frontal: [5, 4], upper: [5, 5] };
