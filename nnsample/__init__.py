"""nnsample: online sampling in the parameter space of a neural network (Plessen), runnable.

>>> import nnsample as ns
>>> ns.init(arch="cpu")                                    # doctest: +SKIP
>>> result = ns.simulate(ns.scenarios.get("exp1"), ns.PlannerConfig(n=512), seed=0)  # doctest: +SKIP
"""

from . import scenarios
from .closed_loop import SimResult, simulate
from .features import Normalisation, Tolerances
from .mission import Mission, RoadPerception, Scenario
from .model import VehicleParams
from .runtime import BackendUnavailable, init, reset
from .sampler import Planner, PlannerConfig

__version__ = "0.1.0"
__all__ = [
    "BackendUnavailable", "Mission", "Normalisation", "Planner", "PlannerConfig",
    "RoadPerception", "Scenario", "SimResult", "Tolerances", "VehicleParams", "init", "reset",
    "scenarios", "simulate", "__version__",
]
