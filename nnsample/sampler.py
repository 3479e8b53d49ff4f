"""TSHC online sampling (Sect. "Step 5: Determining control action") on the Taichi kernels or the
NumPy twin.

Per control step, for ``restart = 1 .. N_restarts`` and ``iteration = 1 .. N_iter_max``: draw
``n`` candidates around the incumbent (candidate 0 is the unperturbed incumbent, candidate ``i`` is
``theta + sigma_i eps_i`` with ``eps_i ~ N(0, I)`` and ``sigma_i`` log-uniform in
``[sigma_min, sigma_max] * sqrt(18 / |theta|)``, by default [0.01, 10]), roll them all out, and
make the best (lexicographic key, see :mod:`nnsample.rollout`: arrivals ranked in 2 s bins, the
virtual velocity constraint with kappa = 1 / s; of the arrivals in the same bin the shortest path
wins, ``reach_tie="length"``, paths within 1 cm alike, then the lower index) the incumbent.
These defaults won the fidelity study of notebook 04 (``python -m nnsample study``, stage 6);
every alternative it measured is a ``PlannerConfig`` option.
Restart 1 starts from ``theta*_{t-1}``; restart ``i`` starts from the result of restart
``i - 1`` (``restart_init="chain"``, the default reading of the paper's
``theta(i) = theta(i - 1)``) or again from ``theta*_{t-1}`` (``"independent"``, the best of the
independent batches wins).

Early termination (``early_exit=True``) evaluates the incumbent first; when it reaches the goal in
arrival bin b (bins of ``q`` steps, ``q = 1`` for the earliest arrival), the batch runs at most
``q b - 1`` steps (``PlannerConfig.batch_bound``) and prunes candidates that can no longer reach.
Under ``reach_tie="length"`` a candidate runs to the end of the incumbent's bin, since reaching in
the same bin with a shorter path also wins.  The selected theta is identical with and without it
(tested).  The incumbent is rolled out once per control step: after that it is always the last
batch's winner, rolled out from the same state, so its result is that winner's key (at index 0,
so that it still wins ties).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from . import network, rng
from .collision import GRID_CELL
from .features import Normalisation, Tolerances
from .model import VehicleParams
from .rollout import (
    ANY_QUANTUM,
    COLLIDED,
    COLLISION_CHECKS,
    FEATURE_FRAMES,
    INDEX_BITS,
    LEN_BITS,
    REACH_TIES,
    REACHED,
    VB_MARGIN,
    rollout_numpy,
)
from .validation import check_array, check_positive, check_positive_int
from .waypoints import check_selection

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
                     primitives="off")
SIGMA_REF_PARAMS = 18  # NN-[5,2,2]: sigma_scale="inv_sqrt_params" leaves its draws unchanged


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
    sigma_max: float = 10.0  # the fidelity study's stage 6 (1.0 before it)
    tolerances: Tolerances = field(default_factory=Tolerances)
    normalisation: Normalisation = field(default_factory=Normalisation)
    restart_init: str = "chain"
    warm_start: str = "last_reached"
    # the rank among candidates that reach the goal: "earliest" arrival, "any" (every arrival
    # alike), or "binned" (arrivals in bins of reach_bin steps; the default, chosen by the
    # fidelity study of notebook 04 with the two fields below)
    reach_rank: str = "binned"
    reach_bin: int = 20
    # ties among arrivals of equal rank: "length" (the shortest path, then the index; the
    # default since the fidelity study's stage 6) or "index" (the lowest candidate index, the
    # incumbent first)
    reach_tie: str = "length"
    length_quantum: float = 0.01  # m: reach_tie="length" ranks path lengths in these units
    # the virtual velocity constraint kappa (1/s; 0: off): |v_goal - v| <= eps_v + kappa d
    v_virtual: float = 1.0
    # speed bounds (v_lo, v_hi) in m/s, None: off; a candidate whose speed leaves them is
    # discarded like a collision, at its last step within them (nnsample.rollout)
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
    # nnsample.collision.collides_swept); "samples": eq. (3) at the samples only, as in the paper
    collision: str = "swept"
    # the setpoint TSHC plans towards: "off", the mission's active waypoint; "rules", the one
    # nnsample.waypoints' rules select (lane change to overtake, the pose in front of a bay)
    waypoint_selection: str = "off"
    # the warm start's offline-encoded motion primitives: "off", or "library" (the committed
    # data/primitives/library.json): each step starts from the best of the last theta* and the
    # library's entries (nnsample.primitives)
    primitives: str = "off"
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
        """Lanes of the CPU kernel: wide lanes for NN-[5,2,2]; the larger networks compile
        (and run) better with 2 (measured: 13 s vs 180 s to compile NN-[5,10,2] at 8 lanes)."""
        if self.lanes is not None:
            return self.lanes
        return 8 if self.n_params <= 32 else 2

    def twin_kwargs(self) -> dict:
        """The settings :func:`nnsample.rollout.rollout_numpy` takes from this config."""
        return dict(layers=self.layers, horizon=self.horizon, ts=self.ts, tol=self.tolerances,
                    norm=self.normalisation, collision=self.collision,
                    reach_quantum=self.reach_quantum, v_virtual=self.v_virtual,
                    feature_frame=self.feature_frame, output=self.output,
                    v_bounds=self.v_bounds, reach_tie=self.reach_tie,
                    length_quantum=self.length_quantum)

    @property
    def reach_quantum(self) -> int:
        """Reach steps per rank among REACHED candidates (:func:`nnsample.rollout.pack_key`)."""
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


@dataclass
class PlanResult:
    theta: np.ndarray  # theta* (float32)
    status: int  # status of theta*'s rollout: REACHED / FREE / COLLIDED
    value: float  # reach step, min distance or collision step
    work: int  # rollout-steps simulated
    keys: list[int]  # winning key of every batch

    @property
    def reached(self) -> bool:
        return self.status == REACHED

    @property
    def collision_free(self) -> bool:
        return self.status != COLLIDED


def _decode(key: int) -> tuple[int, int, int]:
    key = int(key)
    return key >> 60, (key >> INDEX_BITS) & ((1 << 36) - 1), key & ((1 << INDEX_BITS) - 1)


def _value_of(status: int, vcode: int, reach_tie: str = "index") -> float:
    if status == REACHED:  # the reach step's bin (the step itself under reach_rank="earliest")
        return float(vcode >> LEN_BITS if reach_tie == "length" else vcode)
    if status == COLLIDED:
        from .rollout import COLLIDED_BASE

        return float(COLLIDED_BASE - vcode)
    return float(np.array([vcode], dtype=np.int64).astype(np.int32).view(np.float32)[0])


class Planner:
    """TSHC for one vehicle and config; ``plan`` is step 5 of Algorithm 1."""

    def __init__(self, config: PlannerConfig, vehicle: VehicleParams | None = None,
                 point_cell: float | None = GRID_CELL) -> None:
        """``point_cell``: the cell (m) of the kernel's point grid (:func:`nnsample.collision.
        point_grid`), None for one cell (every point scanned); exact either way."""
        if not isinstance(config, PlannerConfig):
            raise ValueError(f"config must be a PlannerConfig, got {config!r}")
        self.config = config
        self.vehicle = vehicle or VehicleParams()
        self.P = config.n_params
        self.point_cell = point_cell
        self.engine = None
        if config.backend == "taichi":
            from .engine import RolloutEngine

            # every kernel a plan launches is compiled (or loaded from Taichi's offline cache)
            # here, so that no tau_a includes compilation
            self.engine = RolloutEngine(config, self.vehicle, config.n, point_cell=point_cell)
            self.engine.warmup()

    # ----------------------------------------------------------------- planning
    def plan(self, z: np.ndarray, a0_prev: float, goal: np.ndarray, obstacles: np.ndarray,
             theta_ws: np.ndarray, seed: int, step: int) -> PlanResult:
        """Run TSHC from state ``z`` towards ``goal``; ``theta_ws`` is theta*_{t-1}."""
        z = check_array("state z", z, (4,))
        goal = check_array("goal", goal, (4,))
        obstacles = check_array("obstacle points", np.asarray(obstacles, float).reshape(-1, 4),
                                (None, 4))
        theta_ws = check_array("theta warm start", theta_ws, (self.P,))
        a0_prev = float(check_array("a0_prev", a0_prev, ()))
        if self.config.backend == "numpy":
            return self._plan_numpy(z, a0_prev, goal, obstacles, theta_ws, seed, step)
        return self._plan_taichi(z, a0_prev, goal, obstacles, theta_ws, seed, step)

    def _better(self, a: tuple, b: tuple | None) -> bool:
        return b is None or a < b

    def _plan_taichi(self, z, a0_prev, goal, obstacles, theta_ws, seed, step) -> PlanResult:
        from .runtime import current

        eng = self.engine
        info = current()
        if info is None or info.generation != eng.runtime.generation:
            raise RuntimeError(
                "the Taichi runtime was reset after this Planner was built; build a new Planner"
            )
        cfg = self.config
        n, H = cfg.n, cfg.horizon
        prm = eng.params(z, a0_prev, goal)
        m = eng.upload_points(obstacles, prm)
        theta_ws32 = theta_ws.astype(np.float32)
        eng.theta_inc.from_numpy(theta_ws32)
        work = 0
        keys: list[int] = []
        overall = None  # best (status, vcode, restart) and its theta, for independent restarts
        commit_idx = -1
        # One launch per batch: it commits the last winner, draws the candidates and rolls them
        # out.  The incumbent's result is known without simulating it again: the incumbent is the
        # last batch's winner, from the same state, so its key is that winner's key at index 0.
        # Only the first batch (and the warm start of independent restarts) rolls it out.
        inc_key = ws_key = None
        for r in range(cfg.n_restarts):
            if cfg.restart_init == "independent" and r > 0:
                eng.theta_inc.from_numpy(theta_ws32)
                commit_idx = -1
                inc_key = ws_key
            for it in range(cfg.n_iter_max):
                key = rng.step_key(seed, step, r, it)
                gen_n = n
                if inc_key is None:  # draw, and roll out the incumbent alone
                    inc_key, w = eng.roll(prm, m, 0, 1, H, eng.key_max, n, key, commit_idx)
                    ws_key = inc_key
                    work += w
                    gen_n, commit_idx = 0, -1
                s0, v0, _ = _decode(inc_key)
                bound = cfg.batch_bound(s0, v0)
                bound = H if bound is None else bound
                kb = inc_key
                if n > 1 and bound > 0:
                    init = inc_key if cfg.incumbent == "compete" else eng.key_max
                    best, w = eng.roll(prm, m, 1, n - 1, bound, init, gen_n, key, commit_idx)
                    if cfg.takes_new(inc_key, best):
                        kb = best
                    work += w
                    commit_idx = -1
                keys.append(kb)
                sb, vb, ib = _decode(kb)
                if ib != 0:
                    commit_idx = ib
                inc_key = kb & ~((1 << INDEX_BITS) - 1)  # the winner, as next batch's incumbent
            if cfg.restart_init == "independent":
                if commit_idx >= 0:
                    eng.commit(commit_idx)
                    commit_idx = -1
                cand_key = (sb, vb, r)
                if self._better(cand_key, overall[0] if overall else None):
                    overall = (cand_key, eng.theta_inc.to_numpy().copy())
        if cfg.restart_init == "independent":
            (sb, vb, _), theta = overall
        else:
            if commit_idx >= 0:
                eng.commit(commit_idx)
            theta = eng.theta_inc.to_numpy().copy()
        return PlanResult(theta, sb, _value_of(sb, vb, cfg.reach_tie), work, keys)

    def _plan_numpy(self, z, a0_prev, goal, obstacles, theta_ws, seed, step) -> PlanResult:
        cfg = self.config
        n = cfg.n
        common = dict(z0=z, a0_prev=a0_prev, goal=goal, obstacles=obstacles, vp=self.vehicle,
                      **cfg.twin_kwargs())
        theta_inc = theta_ws.astype(np.float32)
        work = 0
        keys: list[int] = []
        overall = None
        inc_key = ws_key = None  # the incumbent's key at index 0, carried over as in _plan_taichi
        for r in range(cfg.n_restarts):
            if cfg.restart_init == "independent" and r > 0:
                theta_inc = theta_ws.astype(np.float32)
                inc_key = ws_key
            for it in range(cfg.n_iter_max):
                key = rng.step_key(seed, step, r, it)
                cand = rng.candidates(key, theta_inc, n, *cfg.sigma_bounds)
                if inc_key is None:
                    inc = rollout_numpy(cand[:1], **common)
                    inc_key = ws_key = int(inc.key[0])
                    work += int(inc.steps[0])
                s0, v0, _ = _decode(inc_key)
                bound = cfg.batch_bound(s0, v0)
                kb = inc_key
                if n > 1 and (bound is None or bound > 0):
                    res = rollout_numpy(cand[1:], bound=bound, first_index=1, **common)
                    work += int(res.steps.sum())
                    if cfg.takes_new(inc_key, int(res.key.min())):
                        kb = int(res.key.min())
                keys.append(kb)
                sb, vb, ib = _decode(kb)
                theta_inc = cand[ib].copy()
                inc_key = kb & ~((1 << INDEX_BITS) - 1)
            if cfg.restart_init == "independent":
                cand_key = (sb, vb, r)
                if self._better(cand_key, overall[0] if overall else None):
                    overall = (cand_key, theta_inc.copy())
        if cfg.restart_init == "independent":
            (sb, vb, _), theta_inc = overall
        return PlanResult(theta_inc, sb, _value_of(sb, vb, cfg.reach_tie), work, keys)


def rollout_taichi(theta: np.ndarray, z0: np.ndarray, a0_prev: float, goal: np.ndarray,
                   obstacles: np.ndarray, config: PlannerConfig, vehicle: VehicleParams | None = None,
                   bound: int | None = None, first_index: int = 0, record: bool = False,
                   point_cell: float | None = GRID_CELL):
    """The Taichi rollout of given candidates ``theta`` (n x |theta|, indices ``first_index`` on):
    the twin of :func:`nnsample.rollout.rollout_numpy`, for tests and benchmarks (``point_cell``:
    the point grid's cell, None for one cell, see :class:`Planner`)."""
    from .engine import RolloutEngine
    from .rollout import RolloutResult, pack_key

    vp = vehicle or VehicleParams()
    theta = np.asarray(theta, dtype=np.float32)
    n, P = theta.shape
    H = config.horizon
    total = first_index + n
    eng = RolloutEngine(config, vp, total, cand_slots=total, record=record, point_cell=point_cell)
    full = np.zeros((P, total), dtype=np.float32)
    full[:, first_index:] = theta.T
    eng.cand.from_numpy(full)
    if record:
        eng.traj.from_numpy(np.full((total, H + 1, 4), np.nan, dtype=np.float32))
        eng.ctrl.from_numpy(np.full((total, H, 2), np.nan, dtype=np.float32))
    prm = eng.params(np.asarray(z0, float), float(a0_prev), np.asarray(goal, float))
    m = eng.upload_points(np.asarray(obstacles, dtype=float).reshape(-1, 4), prm)
    best, work = eng.roll(prm, m, first_index, n, H if bound is None else int(bound),
                          eng.key_max)
    sl = slice(first_index, total)
    st, va = eng.status.to_numpy()[sl], eng.value.to_numpy()[sl]
    ln = eng.length.to_numpy()[sl]
    res = RolloutResult(st, va, eng.steps.to_numpy()[sl],
                        pack_key(st, va, np.arange(first_index, total), config.reach_quantum,
                                 ln if config.reach_tie == "length" else None,
                                 config.length_quantum),
                        length=ln.astype(np.float64))
    res.best = best
    res.work = work
    if record:
        res.traj = eng.traj.to_numpy()[sl].astype(np.float64)
        res.ctrl = eng.ctrl.to_numpy()[sl].astype(np.float64)
    return res
