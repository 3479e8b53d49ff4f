"""TSHC online sampling (Sect. "Step 5: Determining control action") on the Taichi kernels or the
NumPy twin.

Per control step, for ``restart = 1 .. N_restarts`` and ``iteration = 1 .. N_iter_max``: draw
``n`` candidates around the incumbent (candidate 0 is the unperturbed incumbent, candidate ``i`` is
``theta + sigma_i eps_i`` with ``eps_i ~ N(0, I)`` and ``sigma_i`` log-uniform in
``[sigma_min, sigma_max] * sqrt(18 / |theta|)``, by default [0.01, 10]), roll them all out, and
make the best (lexicographic key, see :mod:`nnsample.nn.rollout`: arrivals ranked in 2 s bins, the
virtual velocity constraint with kappa = 2 / s; of the arrivals in the same bin the shortest path
wins, ``reach_tie="length"``, paths within 1 cm alike, then the lower index) the incumbent.
These defaults were chosen by the fidelity study (notebook 18, docs/fidelity.md); every
alternative it tried is a ``PlannerConfig`` option.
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

from dataclasses import dataclass

import numpy as np

from nnsample.common.validation import check_array
from nnsample.nn import rng
from nnsample.nn.config import PlannerConfig
from nnsample.nn.rollout import (
    COLLIDED,
    INDEX_BITS,
    LEN_BITS,
    REACHED,
    rollout_numpy,
)
from nnsample.world.collision import GRID_CELL
from nnsample.world.model import VehicleParams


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
        from nnsample.nn.rollout import COLLIDED_BASE

        return float(COLLIDED_BASE - vcode)
    return float(np.array([vcode], dtype=np.int64).astype(np.int32).view(np.float32)[0])


class TSHC:
    """TSHC for one vehicle and config; ``plan`` is step 5 of Algorithm 1."""

    def __init__(self, config: PlannerConfig, vehicle: VehicleParams | None = None,
                 point_cell: float | None = GRID_CELL) -> None:
        """``point_cell``: the cell (m) of the kernel's point grid (:func:`nnsample.world.collision.
        point_grid`), None for one cell (every point scanned); exact either way."""
        if not isinstance(config, PlannerConfig):
            raise ValueError(f"config must be a PlannerConfig, got {config!r}")
        self.config = config
        self.vehicle = vehicle or VehicleParams()
        self.P = config.n_params
        self.point_cell = point_cell
        self.engine = None
        if config.backend == "taichi":
            from nnsample.nn.engine import RolloutEngine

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
        from nnsample.nn.runtime import current

        eng = self.engine
        info = current()
        if info is None or info.generation != eng.runtime.generation:
            raise RuntimeError(
                "the Taichi runtime was reset after this TSHC was built; build a new TSHC"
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
                    # the incumbent's key, as the kernel's init_key in _plan_taichi (cannot_win)
                    init = inc_key if cfg.incumbent == "compete" else None
                    res = rollout_numpy(cand[1:], bound=bound, first_index=1, incumbent_key=init,
                                        **common)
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
    the twin of :func:`nnsample.nn.rollout.rollout_numpy`, for tests and benchmarks (``point_cell``:
    the point grid's cell, None for one cell, see :class:`TSHC`)."""
    from nnsample.nn.engine import RolloutEngine
    from nnsample.nn.rollout import RolloutResult, pack_key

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
