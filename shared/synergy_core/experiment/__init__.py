"""The paper end to end: plan, run, tabulate."""

from .plan import EXPERIMENT_PRESETS, ExperimentPlan, plan_experiment
from .run import run_experiment
from .summary import summary_rows

__all__ = ["EXPERIMENT_PRESETS", "ExperimentPlan", "plan_experiment", "run_experiment", "summary_rows"]
