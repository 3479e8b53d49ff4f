"""The NN sampler's settings: :class:`PlannerConfig`, the paper's hyperparameters (Table II) and
every reading of what the paper leaves open, validated on construction (errors name the field).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from nnsample.common.validation import check_positive, check_positive_int
from nnsample.nn import network, rng
from nnsample.nn.rollout import (
    ANY_QUANTUM,
    COLLISION_CHECKS,
    FEATURE_FRAMES,
    INDEX_BITS,
    LEN_BITS,
    REACH_TIES,
    REACHED,
    VB_MARGIN,
)
from nnsample.nn.waypoints import check_selection
from nnsample.world.collision import check_margin
from nnsample.world.features import Normalisation, Tolerances

INCUMBENT_MODES = ("compete", "ties_to_new", "replace")
REACH_RANKS = ("earliest", "any", "binned")
SIGMA_SCALES = ("none", "inv_sqrt_params", "inv_params")
THETA_INITS = ("zero", "random")
PRIMITIVES = ("off", "library")
#: Fields added after runs were first stored, with the value a run.json without them implies
#: (the check at the samples, and the readings before the fidelity study).
LEGACY_FIELDS = dict(collision="samples", incumbent="compete", reach_bin=10, v_virtual=0.0,
                     sigma_scale="none", theta_init="zero", theta_init_sigma=1.0,
                     feature_frame="predicted", output="tanh", v_bounds=None,
                     waypoint_selection="off", reach_tie="index", length_quantum=0.01,
                     primitives="off", safety_margin_m=0.0)
SIGMA_REF_PARAMS = 18  # NN-[5,2,2]: sigma_scale="inv_sqrt_params" leaves its draws unchanged
#: the stage-6 default of notebook 18's study: today's (stage 8b's) but for the virtual velocity
#: constraint, kappa = 1/s; the studies whose runs were made with it keep it (docs/fidelity.md)
STAGE6 = {"v_virtual": 1.0}
#: networks up to this many parameters run at 8 lanes (NN-[5,10,2]: 82), larger ones at 2
WIDE_LANES_MAX_PARAMS = 96


@dataclass(frozen=True)
class PlannerConfig:
    """Hyperparameters; the defaults are the paper's (Table of hyperparameters)."""

    n: int = 20480
    horizon: int = 200
    n_restarts: int = 15
    n_iter_max: int = 1
    layers: tuple[int, ...] = (5, 2, 2)
    ts: float = 0.1
    sigma_min: float = 0.01
    sigma_max: float = 10.0  # chosen by the fidelity study (docs/fidelity.md)
    tolerances: Tolerances = field(default_factory=Tolerances)
    normalisation: Normalisation = field(default_factory=Normalisation)
    restart_init: str = "chain"
    warm_start: str = "last_reached"
    # the rank among candidates that reach the goal: "earliest" arrival, "any" (every arrival
    # alike), or "binned" (arrivals in bins of reach_bin steps; the default, chosen by the
    # fidelity study of notebook 18 with the two fields below)
    reach_rank: str = "binned"
    reach_bin: int = 20
    # ties among arrivals of equal rank: "length" (the shortest path, then the index; the
    # default, chosen by the fidelity study) or "index" (the lowest candidate index, the
    # incumbent first)
    reach_tie: str = "length"
    length_quantum: float = 0.01  # m: reach_tie="length" ranks path lengths in these units
    # the virtual velocity constraint kappa (1/s; 0: off): |v_goal - v| <= eps_v + kappa d; 2/s
    # chosen by stage 8 of the fidelity study (1/s before it)
    v_virtual: float = 2.0
    # speed bounds (v_lo, v_hi) in m/s, None: off; a candidate whose speed leaves them is
    # discarded like a collision, at its last step within them (nnsample.nn.rollout)
    v_bounds: tuple[float, float] | None = None
    # the frame of the goal deviations over the horizon: the predicted vehicle's at each step, or
    # the vehicle's at the start of the rollout ("start"); the paper allows both readings
    feature_frame: str = "predicted"
    # the output layer: "tanh", or "clip" (linear, clipped to [-1, 1]); hidden layers are tanh
    output: str = "tanh"
    # does the incumbent compete in each batch?  "compete": it is candidate 0 and wins ties;
    # "ties_to_new": a new candidate that ties it (same status, same ranking value) replaces it
    # (neutral drift on the plateau of a sparse reward); "replace": the best new candidate is taken
    # even when it is worse than the incumbent
    incumbent: str = "compete"
    # "none": sigma as drawn; "inv_sqrt_params": sigma * sqrt(18 / |theta|), so that every network's
    # expected perturbation norm sigma sqrt(|theta|) is NN-[5,2,2]'s (whose draws are unchanged);
    # "inv_params": sigma * 18 / |theta|, the larger networks' perturbation norm shrinking as
    # 1 / sqrt(|theta|) (NN-[5,2,2]'s draws again unchanged)
    sigma_scale: str = "inv_sqrt_params"
    # theta at t = 0: "zero", or "random": N(0, theta_init_sigma^2) per parameter, keyed by the seed
    theta_init: str = "zero"
    theta_init_sigma: float = 1.0
    early_exit: bool = True
    # "swept" (default): collisions between the samples too (chord test with a rigorous margin,
    # nnsample.world.collision.collides_swept); "samples": eq. (3) at the samples only, as in the paper
    collision: str = "swept"
    # the setpoint TSHC plans towards: "off", the mission's active waypoint; "rules", the one
    # nnsample.nn.waypoints' rules select (lane change to overtake, the pose in front of a bay)
    waypoint_selection: str = "off"
    # the warm start's offline-encoded motion primitives: "off", or "library" (the committed
    # data/primitives/library.json): each step starts from the best of the last theta* and the
    # library's entries (nnsample.nn.primitives)
    primitives: str = "off"
    # a safety margin (m; 0: the paper's chassis): every collision check of the planner (kernel
    # and twin, samples and swept chords) uses the chassis inflated by it, each edge moved outward
    # by safety_margin_m -- its mitred offset, whose corners reach safety_margin_m * sqrt(2)
    # beyond the rectangle's (nnsample.world.collision.checked_chassis); the independent verifier
    # reports whether a run kept it (nnsample.world.verify)
    safety_margin_m: float = 0.0
    lanes: int | None = None  # candidates per kernel thread; None: 8 for |theta| <= 32, else 2
    backend: str = "taichi"

    def __post_init__(self) -> None:
        for name in ("n", "horizon", "n_restarts", "n_iter_max"):
            check_positive_int(f"PlannerConfig.{name}", getattr(self, name))
        if self.lanes is not None:
            check_positive_int("PlannerConfig.lanes", self.lanes)
        if self.n >= 1 << INDEX_BITS:
            raise ValueError(f"PlannerConfig.n must be < {1 << INDEX_BITS}, got {self.n!r}")
        if self.lanes is not None and self.lanes > 32:
            raise ValueError(f"PlannerConfig.lanes must be <= 32, got {self.lanes!r}")
        object.__setattr__(self, "layers", network.validate_layers(self.layers))
        check_positive("PlannerConfig.ts", self.ts)
        check_positive("PlannerConfig.sigma_min", self.sigma_min)
        check_positive("PlannerConfig.sigma_max", self.sigma_max)
        if self.sigma_min > self.sigma_max:
            raise ValueError(
                f"PlannerConfig.sigma_min must be <= sigma_max, got sigma_min={self.sigma_min!r}, "
                f"sigma_max={self.sigma_max!r}"
            )
        if self.restart_init not in ("chain", "independent"):
            raise ValueError(
                f"PlannerConfig.restart_init must be 'chain' or 'independent', got "
                f"{self.restart_init!r}"
            )
        if self.warm_start not in ("last_reached", "last_best"):
            raise ValueError(
                f"PlannerConfig.warm_start must be 'last_reached' or 'last_best', got "
                f"{self.warm_start!r}"
            )
        if self.reach_rank not in REACH_RANKS:
            raise ValueError(
                f"PlannerConfig.reach_rank must be one of {REACH_RANKS}, got {self.reach_rank!r}"
            )
        check_positive_int("PlannerConfig.reach_bin", self.reach_bin)
        if not (isinstance(self.v_virtual, (int, float)) and math.isfinite(self.v_virtual)
                and self.v_virtual >= 0):
            raise ValueError(f"PlannerConfig.v_virtual must be a finite number >= 0 (0: off), got "
                             f"{self.v_virtual!r}")
        if self.v_bounds is not None:
            vb = self.v_bounds
            ok = (isinstance(vb, (tuple, list)) and len(vb) == 2
                  and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                          and math.isfinite(v) for v in vb))
            if not ok or not vb[1] - vb[0] > 2 * VB_MARGIN:
                raise ValueError(f"PlannerConfig.v_bounds must be None or (v_lo, v_hi) in m/s, finite, "
                                 f"v_hi - v_lo > {2 * VB_MARGIN:g}, got {vb!r}")
            object.__setattr__(self, "v_bounds", (float(vb[0]), float(vb[1])))
        for name, allowed in (("incumbent", INCUMBENT_MODES), ("sigma_scale", SIGMA_SCALES),
                              ("reach_tie", REACH_TIES),
                              ("theta_init", THETA_INITS), ("feature_frame", FEATURE_FRAMES),
                              ("output", network.OUTPUTS), ("primitives", PRIMITIVES)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"PlannerConfig.{name} must be one of {allowed}, got "
                                 f"{getattr(self, name)!r}")
        check_positive("PlannerConfig.theta_init_sigma", self.theta_init_sigma)
        check_positive("PlannerConfig.length_quantum", self.length_quantum)
        if self.collision not in COLLISION_CHECKS:
            raise ValueError(
                f"PlannerConfig.collision must be 'swept' or 'samples', got {self.collision!r}"
            )
        check_selection(self.waypoint_selection)
        object.__setattr__(self, "safety_margin_m",
                           check_margin("PlannerConfig.safety_margin_m", self.safety_margin_m))
        if self.backend not in ("taichi", "numpy"):
            raise ValueError(f"PlannerConfig.backend must be 'taichi' or 'numpy', got {self.backend!r}")
        if not isinstance(self.tolerances, Tolerances):
            raise ValueError(f"PlannerConfig.tolerances must be a Tolerances, got {self.tolerances!r}")
        if not isinstance(self.normalisation, Normalisation):
            raise ValueError(
                f"PlannerConfig.normalisation must be a Normalisation, got {self.normalisation!r}"
            )

    @property
    def n_params(self) -> int:
        return network.n_params(self.layers)

    @property
    def lane_count(self) -> int:
        """Lanes of the CPU kernel: 8 (one AVX vector) up to NN-[5,10,2]'s 82 parameters; the
        larger networks run faster, and compile far faster, with 2 (docs/performance.md)."""
        if self.lanes is not None:
            return self.lanes
        return 8 if self.n_params <= WIDE_LANES_MAX_PARAMS else 2

    def twin_kwargs(self) -> dict:
        """The settings :func:`nnsample.nn.rollout.rollout_numpy` takes from this config."""
        return dict(layers=self.layers, horizon=self.horizon, ts=self.ts, tol=self.tolerances,
                    norm=self.normalisation, collision=self.collision,
                    reach_quantum=self.reach_quantum, v_virtual=self.v_virtual,
                    feature_frame=self.feature_frame, output=self.output,
                    v_bounds=self.v_bounds, reach_tie=self.reach_tie,
                    length_quantum=self.length_quantum, margin=self.safety_margin_m)

    @property
    def reach_quantum(self) -> int:
        """Reach steps per rank among REACHED candidates (:func:`nnsample.nn.rollout.pack_key`)."""
        return {"earliest": 1, "any": ANY_QUANTUM}.get(self.reach_rank, self.reach_bin)

    @property
    def sigma_bounds(self) -> tuple[float, float]:
        """The range of the per-candidate sigma after ``sigma_scale``."""
        f = 1.0
        if self.sigma_scale == "inv_sqrt_params":
            f = math.sqrt(SIGMA_REF_PARAMS / self.n_params)
        elif self.sigma_scale == "inv_params":
            f = SIGMA_REF_PARAMS / self.n_params
        return self.sigma_min * f, self.sigma_max * f

    def initial_theta(self, seed: int) -> np.ndarray:
        """theta*_{-1}: zero, or N(0, theta_init_sigma^2) drawn from the seed's own key."""
        if self.theta_init == "zero":
            return np.zeros(self.n_params, dtype=np.float32)
        key = rng.step_key(seed, 0xFFFFFFFF, 0xFFFFFFFF)
        eps = rng.normal(key, 0, np.arange(self.n_params))
        return (self.theta_init_sigma * eps).astype(np.float32)

    def batch_bound(self, status: int, value: int) -> int | None:
        """Steps the new candidates of a batch need, given the incumbent's (status, value code):
        ``None`` for the whole horizon.  Exact: a candidate stopped at the bound cannot win."""
        if not self.early_exit or status != REACHED or self.incumbent == "replace":
            return None
        q = self.reach_quantum  # value is the incumbent's bin: it reached at a step in q*value ..
        if self.reach_tie == "length":
            value >>= LEN_BITS
        if self.incumbent == "compete" and self.reach_tie == "index":
            return max(q * value - 1, 0)  # a winner must reach in an earlier bin
        b = q * value + q - 1  # reaching in the same bin can suffice (ties_to_new, length)
        return b if b < self.horizon else None

    def takes_new(self, inc_key: int, new_key: int) -> bool:
        """Does the best new candidate (``new_key``) replace the incumbent (``inc_key``)?"""
        if self.incumbent == "replace":
            return True
        ranks = INDEX_BITS  # compare (status, value) without the index
        if self.incumbent == "ties_to_new":
            return (new_key >> ranks) <= (inc_key >> ranks)
        return (new_key >> ranks) < (inc_key >> ranks)

    @property
    def nominal_work(self) -> int:
        """Rollout-steps per control step without early termination: n N_restarts N_iter H."""
        return self.n * self.n_restarts * self.n_iter_max * self.horizon

    def with_(self, **kw) -> PlannerConfig:
        return replace(self, **kw)


def paper_config() -> PlannerConfig:
    """n = 20480, H = 200, N_restarts = 15, N_iter_max = 1 (the paper's Table II)."""
    return PlannerConfig()


def quick_config() -> PlannerConfig:
    """CI and interactive tries: n = 512, everything else as the paper."""
    return PlannerConfig(n=512)
