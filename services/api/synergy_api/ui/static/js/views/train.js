// A train job: learning curves from its series (one point per PPO update), live, with
// the paper's final errors for the same target set as dashed reference lines.

import { Series } from "../series.js";
import { lineChart } from "../charts.js";
import { el } from "../dom.js";
import { paperFigures, trainedPolicy } from "../paper.js";

export function mount(root, job) {
  const targetSet = job.params?.task?.target_set || "horizontal";
  root.append(el("h2", { text: "learning curves" }));
  let status = job.status, drawing = null;
  return {
    async update(j) {
      status = j.status;
      // The charts are drawn once the paper's reference lines are known.
      drawing ??= paperFigures().then((paper) => draw(root, job.id, targetSet, trainedPolicy(paper, targetSet)))
        .catch((e) => { drawing = null; throw e; });
      (await drawing).follow(() => status);
    },
  };
}

function draw(root, jobId, targetSet, ref) {
  const refs = ref ? [
    { label: `paper's ${targetSet} policy at the target, ${ref.target} cm`, value: ref.target, colour: "#1f77b4" },
    { label: `paper's ${targetSet} policy back home, ${ref.home} cm`, value: ref.home, colour: "#d62728" },
  ] : [];
  const box = el("div", { class: "charts" });
  root.append(box);
  const errors = lineChart(box, {
    title: "reach error (cm)", xLabel: "steps", yLabel: "cm", refs,
    series: [{ label: "at the target" }, { label: "back home" }, { label: "at the target (deterministic)" }, { label: "back home (deterministic)" }],
  });
  const ret = lineChart(box, { title: "mean episode return", xLabel: "steps", yLabel: "return", series: [{ label: "return" }] });
  const count = el("p", { class: "muted", text: "no PPO update yet" });
  root.append(count);
  const series = new Series(jobId, (_, all) => {
    const xs = all.map((p) => p.steps);
    errors.set(xs, ["target_error_cm", "home_error_cm", "eval_target_error_cm", "eval_home_error_cm"].map((k) => all.map((p) => p[k])));
    ret.set(xs, [all.map((p) => p.return)]);
    count.textContent = `${all.length} PPO updates, ${xs[xs.length - 1]} steps`;
  });
  return series;
}
