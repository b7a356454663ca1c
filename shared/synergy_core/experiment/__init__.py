"""The paper end to end: plan, run, tabulate."""

from .plan import PRESETS, ExperimentPlan, plan_experiment
from .run import run_experiment
from .summary import summary_rows

__all__ = ["PRESETS", "ExperimentPlan", "plan_experiment", "run_experiment", "summary_rows"]
