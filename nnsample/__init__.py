"""nnsample: online sampling in the parameter space of a neural network (Plessen), runnable.

>>> import nnsample as ns
>>> ns.init(arch="cpu")                                    # doctest: +SKIP
>>> result = ns.simulate(ns.scenarios.get("exp1"), ns.PlannerConfig(n=512), seed=0)  # doctest: +SKIP
"""

import os as _os

_os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")  # no banner on stdout

from . import scenarios  # noqa: E402
from .closed_loop import SimResult, simulate  # noqa: E402
from .features import Normalisation, Tolerances  # noqa: E402
from .mission import Mission, RoadPerception, Scenario  # noqa: E402
from .model import VehicleParams  # noqa: E402
from .runtime import BackendUnavailable, init, reset  # noqa: E402
from .sampler import Planner, PlannerConfig  # noqa: E402

__version__ = "0.1.0"
__all__ = [
    "BackendUnavailable", "Mission", "Normalisation", "Planner", "PlannerConfig",
    "RoadPerception", "Scenario", "SimResult", "Tolerances", "VehicleParams", "init", "reset",
    "scenarios", "simulate", "__version__",
]
