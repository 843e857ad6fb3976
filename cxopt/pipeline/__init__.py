"""The solve pipeline: warm starts, multi-start NLP solves, verification, loads."""

from .distinct import GraspPoint, grasp_point, representatives, same_grasp
from .run import Attempt, Pipeline, SolveReport, run, solve
from .warmstart import WarmStart, WarmStarter, WarmStartSettings

__all__ = ["Attempt", "GraspPoint", "Pipeline", "SolveReport", "WarmStart", "WarmStartSettings", "WarmStarter",
           "grasp_point", "representatives", "run", "same_grasp", "solve"]
