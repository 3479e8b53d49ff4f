"""MPPI's settings."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ...features import Normalisation, Tolerances


@dataclass(frozen=True)
class MPPIConfig:
    """MPPI settings; ``lambda_`` and the noise were chosen by the sweep of notebook 13
    (experiments 1 and 5 only)."""

    K: int = 4096
    horizon: int = 200
    ts: float = 0.1
    lambda_: float = 1.0
    sigma_rate: float = 1.0  # std of rho (steering rate, units of the rate limit)
    sigma_a1: float = 0.5  # std of a[1]
    # the state cost must dominate MPPI's control-cost term lambda U' Sigma^-1 eps (order
    # lambda * 2 H per sequence); with w_goal = 1 it did not and MPPI drove off (notebook 13)
    w_goal: float = 100.0
    w_terminal: float = 1000.0
    collision_penalty: float = 1.0e5
    budget: str = "equal-time"
    threads: int = 1
    dtype: str = "float32"
    tolerances: Tolerances = field(default_factory=Tolerances)
    normalisation: Normalisation = field(default_factory=Normalisation)

    def __post_init__(self) -> None:
        for name in ("K", "horizon", "threads"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or int(v) <= 0:
                raise ValueError(f"MPPIConfig.{name} must be a positive integer, got {v!r}")
        for name in ("ts", "lambda_", "sigma_rate", "sigma_a1", "collision_penalty"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"MPPIConfig.{name} must be a positive finite number, got {v!r}")
        for name in ("w_goal", "w_terminal"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
                raise ValueError(f"MPPIConfig.{name} must be a finite number >= 0, got {v!r}")
        if self.dtype not in ("float32", "float64"):
            raise ValueError(f"MPPIConfig.dtype must be 'float32' or 'float64', got {self.dtype!r}")

    def with_(self, **kw) -> MPPIConfig:
        return replace(self, **kw)

