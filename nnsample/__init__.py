"""nnsample: online sampling in the parameter space of a neural network (Plessen), runnable.

>>> import nnsample as ns
>>> ns.init(arch="cpu")                                    # doctest: +SKIP
>>> result = ns.simulate(ns.scenarios.get("exp1"), ns.PlannerConfig(n=512), seed=0)  # doctest: +SKIP
"""

import os as _os

_os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")  # no banner on stdout
# The MPPI peer (torch) gives the same bits on every x86-64 CPU with AVX2 when ATen runs its AVX2
# kernels and MKL its CPU-independent code path: a run recorded on an AMD EPYC then replays on an
# AVX-512 Xeon.  Read by torch when it loads, so they must be set before torch is imported.
_os.environ.setdefault("ATEN_CPU_CAPABILITY", "avx2")
_os.environ.setdefault("MKL_CBWR", "COMPATIBLE")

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
