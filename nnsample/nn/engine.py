"""The Taichi rollout engine: the kernels of one config and vehicle and the device buffers they
launch on (candidates, incumbent, per-candidate results, obstacle points and their grid).

:class:`~nnsample.nn.tshc.TSHC` drives one engine per control loop; :func:`nnsample.nn.tshc.
rollout_taichi` and the benchmarks build one for given candidates.  Every launch of the rollout
kernel goes through :meth:`RolloutEngine.roll`, so its long argument list is spelled once.
"""

from __future__ import annotations

import math

import numpy as np

from nnsample.nn import kernels as K
from nnsample.nn import runtime
from nnsample.nn import stages as S
from nnsample.nn.rollout import VB_MARGIN
from nnsample.world.collision import MOVING_MIN, checked_chassis, moving_grid, point_grid
from nnsample.world.model import VehicleParams


def kernel_params(config, vehicle: VehicleParams, z: np.ndarray, a0_prev: float,
                  goal: np.ndarray) -> np.ndarray:
    """The kernels' parameter vector (``stages.P_*``) for one control step; the point grid's
    fields are set by :meth:`RolloutEngine.upload_points`."""
    cfg, vp = config, vehicle
    tol, nm = cfg.tolerances, cfg.normalisation
    p = np.zeros(S.N_PRM, dtype=np.float32)
    p[S.P_Z0 : S.P_Z0 + 4] = z
    p[S.P_AP] = a0_prev
    p[S.P_GOAL : S.P_GOAL + 4] = goal
    p[S.P_TS] = cfg.ts
    p[S.P_L] = vp.wheelbase
    p[S.P_KR] = vp.lr / vp.wheelbase
    p[S.P_DMAX] = vp.delta_max
    p[S.P_RATE] = vp.rate_limit(cfg.ts)
    p[S.P_UVMIN] = vp.uv_min
    p[S.P_UVMAX] = vp.uv_max
    p[S.P_TOL : S.P_TOL + 4] = (tol.xi, tol.eta, tol.phi, tol.v)
    p[S.P_INORM : S.P_INORM + 4] = (1 / nm.xi, 1 / nm.eta, 1 / nm.phi, 1 / nm.v)
    p[S.P_SMIN], p[S.P_SMAX] = cfg.sigma_bounds
    p[S.P_SECB] = vp.max_sec_beta
    p[S.P_TDMAX] = math.tan(vp.delta_max)
    p[S.P_RANK] = cfg.reach_quantum
    p[S.P_VV] = cfg.v_virtual
    p[S.P_FF] = 1.0 if cfg.feature_frame == "start" else 0.0
    p[S.P_OUT] = 1.0 if cfg.output == "clip" else 0.0
    p[S.P_LT] = 1.0 / cfg.length_quantum if cfg.reach_tie == "length" else 0.0
    p[S.P_RC] = checked_chassis(vp.chassis, cfg.safety_margin_m)[1]  # the inflated chassis' radius
    if cfg.v_bounds is not None:
        p[S.P_VBON] = 1.0
        p[S.P_VLO], p[S.P_VHI] = cfg.v_bounds[0] + VB_MARGIN, cfg.v_bounds[1] - VB_MARGIN
    p[S.P_GIC] = p[S.P_GNX] = p[S.P_GNY] = 1.0  # one empty cell until upload_points
    return p


def set_grid_prm(prm: np.ndarray, grid) -> None:
    """The point grid's fields of the kernel parameters (:func:`nnsample.world.collision.point_grid`)."""
    prm[S.P_GX0], prm[S.P_GY0], prm[S.P_GIC] = grid.x0, grid.y0, grid.inv
    prm[S.P_GNX], prm[S.P_GNY], prm[S.P_GNM] = grid.nx, grid.ny, grid.n_moving


def set_moving_prm(prm: np.ndarray, mg, moff: int, ioff: int) -> None:
    """The moving points' windows in the kernel parameters (:func:`nnsample.world.collision.
    moving_grid`), their cells at ``moff`` and indices at ``ioff`` of the ``cells`` array."""
    if ioff + len(mg.idx) >= 1 << 24:
        raise ValueError(f"too many obstacle points for the kernel's grid: {ioff + len(mg.idx)} "
                         f"cell entries (at most {1 << 24})")
    prm[S.P_MX0], prm[S.P_MY0], prm[S.P_MIC] = mg.x0, mg.y0, mg.inv
    prm[S.P_MNX], prm[S.P_MNY], prm[S.P_MWIN], prm[S.P_MEXT] = mg.nx, mg.ny, mg.window, mg.ext
    prm[S.P_MOFF], prm[S.P_IOFF] = moff, ioff


#: a warm-up longer than this (s) is announced on stderr: a compile takes minutes
#: (data/bench/compile.csv), a load from Taichi's offline cache seconds (its LLVM IR is still
#: compiled to machine code), so a load may be announced too
NOTICE_AFTER_S = 1.0


class RolloutEngine:
    """Kernels and buffers for ``n`` candidate slots (``cand_slots`` columns of candidates, at
    least ``n``) of ``config``'s network; ``record`` keeps every rollout's states and controls.
    ``point_cell``: the cell (m) of the point grid (:func:`nnsample.world.collision.point_grid`), None
    for one cell (every point scanned); exact either way."""

    def __init__(self, config, vehicle: VehicleParams, n: int, cand_slots: int | None = None,
                 record: bool = False, point_cell: float | None = None) -> None:
        import taichi as ti

        self.runtime = runtime.ensure_init()
        self.config, self.vehicle, self.point_cell = config, vehicle, point_cell
        # the chassis half-planes are compile-time constants: those of the chassis inflated by
        # the safety margin (exactly the chassis' at 0, so the paper's kernels are unchanged)
        hp = checked_chassis(vehicle.chassis, config.safety_margin_m)[0]
        self.k = runtime.kernels(config.layers, config.lane_count, hp, record,
                                 config.collision == "swept")
        P, H = config.n_params, config.horizon
        if cand_slots is None:
            cand_slots = K.padding_for(n, self.k.gen_lanes)
        self.cand = ti.ndarray(ti.f32, shape=(P, cand_slots))
        self.theta_inc = ti.ndarray(ti.f32, shape=(P,))
        self.status = ti.ndarray(ti.i32, shape=(n,))
        self.value = ti.ndarray(ti.f32, shape=(n,))
        self.steps = ti.ndarray(ti.i32, shape=(n,))
        self.length = ti.ndarray(ti.f32, shape=(n,))
        self.acc = np.zeros(2, dtype=np.int64)  # [best key, rollout-steps]; zero-copy on CPU
        self.traj = ti.ndarray(ti.f32, shape=(n, H + 1, 4) if record else (1, 1, 4))
        self.ctrl = ti.ndarray(ti.f32, shape=(n, H, 2) if record else (1, 1, 2))
        self.aux = ti.ndarray(ti.f32, shape=(2,))
        self._obs_cap = self._cell_cap = 0
        self._cells = None  # what the device's cell array holds
        self._grid = None  # the last upload's points and their grid
        self._reserve_points(1)
        self._reserve_cells(2)

    @property
    def key_max(self) -> int:
        return self.k.key_max

    def params(self, z: np.ndarray, a0_prev: float, goal: np.ndarray) -> np.ndarray:
        return kernel_params(self.config, self.vehicle, z, a0_prev, goal)

    def _reserve_points(self, m: int) -> None:
        import taichi as ti

        if m > self._obs_cap:
            self.obsv = ti.ndarray(ti.f32, shape=(m, 4))
            self._obs_cap = m

    def _reserve_cells(self, c: int) -> None:
        import taichi as ti

        if c > self._cell_cap:
            self._cell_cap = 1 << max(int(c - 1).bit_length(), 1)
            self.cells = ti.ndarray(ti.i32, shape=(self._cell_cap,))
            self._cells = None

    def upload_points(self, obstacles: np.ndarray, prm: np.ndarray) -> int:
        """Copy the obstacle points to the device in the kernel's order, with their grid in
        ``prm``; returns their number."""
        m = len(obstacles)
        self._reserve_points(max(m, 1))
        if m == 0:
            return 0
        last = self._grid
        if last is not None and last[0].shape == obstacles.shape and np.array_equal(last[0], obstacles):
            grid = last[1]  # the same points as the last upload's (a static scene)
        else:
            grid = point_grid(obstacles, self.point_cell)
            self._grid = (obstacles.copy(), grid)
        set_grid_prm(prm, grid)
        ordered = np.ascontiguousarray(obstacles[grid.order])
        self.k.setup_obstacles(ordered.astype(np.float32), self.obsv, m, prm, self.aux)
        cells = grid.cells
        if self.point_cell is not None and grid.n_moving >= MOVING_MIN:
            mg = moving_grid(ordered[: grid.n_moving], self.config.ts, self.config.horizon)
            set_moving_prm(prm, mg, len(cells), len(cells) + len(mg.cells))
            cells = np.concatenate([cells, mg.cells, mg.idx])
        if self._cells is None or not np.array_equal(self._cells, cells):
            self._reserve_cells(len(cells))
            buf = np.zeros(self._cell_cap, dtype=np.int32)
            buf[: len(cells)] = cells
            self.cells.from_numpy(buf)
            self._cells = cells
        return m

    def roll(self, prm: np.ndarray, m: int, first: int, count: int, bound: int, init_key: int,
             gen_n: int = 0, gen_key: int = 0, commit_idx: int = -1,
             horizon: int | None = None) -> tuple[int, int]:
        """Roll out candidates ``first .. first + count - 1`` for at most ``bound`` steps against
        the ``m`` uploaded points; with ``gen_n > 0`` first commit ``commit_idx`` and draw ``gen_n``
        candidates with ``gen_key``.  Returns (best key, init_key included; rollout-steps)."""
        H = self.config.horizon if horizon is None else horizon
        self.k.rollout(self.cand, self.theta_inc, prm, self.obsv, m, self.cells, self.aux,
                          first, count, H, bound, self.status, self.value, self.steps, self.length,
                       self.acc, 1, init_key, gen_n, np.uint32(gen_key), commit_idx, self.traj, self.ctrl)
        return int(self.acc[0]), int(self.acc[1])

    def commit(self, idx: int) -> None:
        """The incumbent becomes candidate ``idx``."""
        self.k.commit(self.cand, self.theta_inc, idx)

    def generate(self, prm: np.ndarray, key: int, n: int, commit_idx: int = -1) -> None:
        """Draw ``n`` candidates around the incumbent with ``key`` (tests and tools)."""
        self.k.generate(self.cand, self.theta_inc, prm, np.uint32(key), n, commit_idx)

    def variant(self) -> str:
        """The compiled variant in words: network, lanes, collision check, recording, arch."""
        cfg = self.config
        rec = ", recording" if self.traj.shape[0] > 1 else ""
        margin = f", safety margin {cfg.safety_margin_m:g} m" if cfg.safety_margin_m else ""
        return (f"NN-[{','.join(map(str, cfg.layers))}], {cfg.lane_count} lanes, "
                f"{cfg.collision} collision check{margin}{rec}, {self.runtime.arch}")

    def warmup(self, notice_after_s: float = NOTICE_AFTER_S) -> float:
        """Compile (or load from Taichi's offline cache) every kernel a plan launches; returns the
        seconds it took.  When that takes longer than ``notice_after_s``, one line on stderr says
        which variant is being prepared, and that the first use compiles it."""
        import sys
        import threading
        import time

        def notice():
            print(f"nnsample: preparing the rollout kernels ({self.variant()}): the first use "
                  f"compiles them, later runs load them from Taichi's cache", file=sys.stderr,
                  flush=True)

        timer = threading.Timer(notice_after_s, notice) if math.isfinite(notice_after_s) else None
        t0 = time.perf_counter()
        if timer is not None:
            timer.daemon = True
            timer.start()
        try:
            prm = self.params(np.zeros(4), 0.0, np.array([1.0, 0.0, 0.0, 0.0]))
            self.roll(prm, 0, 0, 1, 1, self.key_max, gen_n=1, horizon=1)
            self.commit(0)
            self.k.setup_obstacles(np.zeros((1, 4), np.float32), self.obsv, 0, prm, self.aux)
        finally:
            if timer is not None:
                timer.cancel()
        return time.perf_counter() - t0
