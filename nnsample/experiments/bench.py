"""``python -m nnsample bench {kernel,numpy,closed-loop,scaling,profile,compile,all}``: speed,
never a test.

Every command prints CSV rows and appends them to ``--out`` (a CSV file; for ``all`` a folder)
with the arch, device name, threads, git commit and all settings.  Absolute figures drift with a
shared machine, so ``kernel`` also times the hand-vectorised C reference of
``../shared/reference/roll_bench.c`` (when it and gcc are present) in the same run and reports
the ratio.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import shutil
import statistics
import subprocess
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from nnsample.common.paths import REPO

C_REF = REPO / "scripts" / "reference" / "roll_bench.c"  # the hardware ceiling (its README)
NETS = {"522": (5, 2, 2), "5102": (5, 10, 2), "510102": (5, 10, 10, 2)}


def _init(args):
    from nnsample.nn.runtime import current, init

    info = current()
    if info is None or (args.arch and info.arch != args.arch) or (
            args.threads and info.threads != args.threads):
        info = init(arch=args.arch, threads=args.threads)
    return info


def _meta(info, **settings) -> dict:
    from nnsample.experiments.provenance import git_commit

    return dict(arch=info.arch, device=info.device, threads=info.threads or os.cpu_count(),
                commit=git_commit(), **settings)


def _emit(rows: list[dict], out: Path | None) -> None:
    keys = list(dict.fromkeys(k for r in rows for k in r))
    w = csv.DictWriter(__import__("sys").stdout, fieldnames=keys, restval="")
    w.writeheader()
    w.writerows(rows)
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        exists = out.exists() and out.stat().st_size > 0
        if exists:
            with open(out) as f:
                old = next(csv.reader(f), [])
            keys = old + [k for k in keys if k not in old]
        rows_all = []
        if exists:
            with open(out) as f:
                rows_all = list(csv.DictReader(f))
        rows_all += rows
        tmp = out.with_name(out.name + ".tmp")
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys, restval="")
            w.writeheader()
            w.writerows(rows_all)
        os.replace(tmp, out)


def reference_c(n: int, horizon: int, obstacles: bool, reps: int = 3) -> float | None:
    """rollout-steps/s of the hand-vectorised C reference (None if it cannot be built here)."""
    if not C_REF.exists() or shutil.which("gcc") is None:
        return None
    exe = Path(tempfile.gettempdir()) / "nnsample_roll_bench"
    if not exe.exists():
        r = subprocess.run(["gcc", "-O3", "-ffast-math", "-mavx2", "-mfma", "-fopenmp", str(C_REF),
                            "-o", str(exe), "-lm"], capture_output=True, text=True, check=False)
        if r.returncode != 0:
            return None
    env = dict(os.environ, OMP_NUM_THREADS=str(os.cpu_count()))
    r = subprocess.run([str(exe), str(n), str(horizon), "1", "1" if obstacles else "0", str(reps)],
                       capture_output=True, text=True, env=env, check=False)
    try:
        return float(r.stdout.split("->")[1].split()[0])
    except (IndexError, ValueError):
        return None


# experiment 5's lot: the kerb with the parking bay, and the wall opposite (the polylines through
# the paper's 20 points); neighbouring lots repeat it every 13 m along x and 15 m along y
LOT_KERB = ((-6.5, -2.0), (-2.5, -2.0), (-2.5, -7.0), (2.5, -7.0), (2.5, -2.0), (6.5, -2.0))
LOT_WALL = ((-4.0, 6.0), (4.0, 6.0))
LOT_PERIOD = (13.0, 15.0)


def _along(poly, k: int) -> np.ndarray:
    """``k >= 2`` points evenly spaced by arc length along a polyline, both ends included."""
    p = np.asarray(poly, dtype=float)
    seg = np.hypot(*np.diff(p, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.linspace(0.0, cum[-1], k)
    return np.column_stack([np.interp(s, cum, p[:, 0]), np.interp(s, cum, p[:, 1])])


def _poly_len(poly) -> float:
    return float(np.hypot(*np.diff(np.asarray(poly, dtype=float), axis=0).T).sum())


def lot_outline(m: int, spacing: float = 0.1) -> np.ndarray:
    """``m`` static obstacle points (4-D) of experiment 5's parking lot: 20 is the paper's points;
    up to the outline at ``spacing`` (312 points at 0.1 m) the outline (kerb with the bay, and
    the opposite wall) sampled evenly with ``m`` points; beyond, the outline every ``spacing`` m
    and then the neighbouring lots' outlines (the same lot repeated every 13 m along x and 15 m
    along y), nearest first, until there are ``m``."""
    from nnsample.world.scenarios import exp5_points

    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 4:
        raise ValueError(f"lot_outline: m must be an integer >= 4, got {m!r}")
    if m == 20:
        return exp5_points()
    lk, lw = _poly_len(LOT_KERB), _poly_len(LOT_WALL)
    nk, nw = int(round(lk / spacing)) + 1, int(round(lw / spacing)) + 1
    if m <= nk + nw:
        kk = max(int(round(m * lk / (lk + lw))), 2)
        xy = np.vstack([_along(LOT_KERB, kk), _along(LOT_WALL, m - kk)])
    else:
        own = np.vstack([_along(LOT_KERB, nk), _along(LOT_WALL, nw)])
        tiles = sorted(((i, j) for i in range(-40, 41) for j in range(-40, 41) if (i, j) != (0, 0)),
                       key=lambda t: (math.hypot(t[0] * LOT_PERIOD[0], t[1] * LOT_PERIOD[1]), t))
        blocks, seen, n = [own], {tuple(np.round(q, 6)) for q in own}, len(own)
        for i, j in tiles:
            b = own + [i * LOT_PERIOD[0], j * LOT_PERIOD[1]]
            keep = [tuple(np.round(q, 6)) not in seen for q in b]
            seen.update(tuple(np.round(q, 6)) for q in b)
            blocks.append(b[keep])
            n += int(np.sum(keep))
            if n >= m:
                break
        xy = np.vstack(blocks)[:m]
    return np.column_stack([xy, np.zeros((len(xy), 2))])


def _far_points(m: int) -> np.ndarray:
    ang = np.linspace(0, 2 * math.pi, max(m, 0), endpoint=False)
    return np.column_stack([1e4 * np.cos(ang), 1e4 * np.sin(ang), np.zeros(m), np.zeros(m)])


def kernel(args, info) -> list[dict]:
    """One restart of rollouts over fixed random theta, no early stopping (obstacle points far
    away, so every rollout runs the whole horizon), after a warm-up."""
    import taichi as ti

    from nnsample.nn.config import PlannerConfig
    from nnsample.nn.tshc import TSHC

    cfg = PlannerConfig(n=args.n, horizon=args.horizon, lanes=args.lanes, layers=NETS[args.nn],
                        early_exit=False, collision=getattr(args, "collision", "swept"))
    e = TSHC(cfg).engine
    theta = (np.random.default_rng(0).normal(size=e.cand.shape) * 0.5).astype(np.float32)
    e.cand.from_numpy(theta)
    prm = e.params(np.zeros(4), 0.0, np.array([1e3, 0.0, 0.0, 0.0]))
    m = e.upload_points(_far_points(args.obstacles), prm)
    run = lambda: e.roll(prm, m, 0, cfg.n, cfg.horizon, e.key_max)
    run()
    ti.sync()
    times = []
    for _ in range(args.reps):
        t0 = time.perf_counter()
        run()
        ti.sync()
        times.append(time.perf_counter() - t0)
    work = int(e.acc[1])
    rate = work / min(times)
    ref = None if args.no_reference or info.arch != "cpu" else reference_c(
        cfg.n, cfg.horizon, m > 0)
    return [_meta(info, bench="kernel", lanes=cfg.lane_count, n=cfg.n, horizon=cfg.horizon,
                  obstacles=m, collision=cfg.collision, nn=args.nn, reps=args.reps,
                  seconds_median=statistics.median(times), seconds_min=min(times),
                  rollout_steps=work, rollout_steps_per_s=rate,
                  c_reference_steps_per_s=ref,
                  ratio_to_c=(rate / ref) if ref else None)]


def numpy_bench(args, info) -> list[dict]:
    """The same rollouts through the NumPy twin and the Taichi kernel, and one whole plan() at the
    given restarts on both backends (experiment 5's start, its 20 obstacle points by default)."""
    from nnsample.nn.config import PlannerConfig
    from nnsample.nn.rollout import rollout_numpy
    from nnsample.nn.tshc import TSHC, rollout_taichi
    from nnsample.world import scenarios

    cfg = PlannerConfig(n=args.n, horizon=args.horizon, lanes=args.lanes, layers=NETS[args.nn],
                        n_restarts=args.restarts)
    sc = scenarios.get("exp5-3wp")
    pts = sc.perceive(sc.mission.start, 0.0)
    if args.obstacles != len(pts):
        pts = np.vstack([pts, _far_points(max(args.obstacles - len(pts), 0))])[: args.obstacles]
    theta = np.random.default_rng(0).normal(size=(cfg.n, cfg.n_params)) * 0.5
    z0, goal = sc.mission.start, sc.mission.waypoints[0]
    rollout_taichi(theta[:64], z0, 0.0, goal, pts, cfg)
    t0 = time.perf_counter()
    rt = rollout_taichi(theta, z0, 0.0, goal, pts, cfg)
    t_ti = time.perf_counter() - t0
    t0 = time.perf_counter()
    rn = rollout_numpy(theta, z0, 0.0, goal, pts, vp=sc.vehicle, **cfg.twin_kwargs())
    t_np = time.perf_counter() - t0
    rows = [_meta(info, bench="numpy-rollouts", n=cfg.n, horizon=cfg.horizon, obstacles=len(pts),
                  nn=args.nn, lanes=cfg.lane_count, taichi_s=t_ti, numpy_s=t_np,
                  taichi_steps=int(rt.steps.sum()), numpy_steps=int(rn.steps.sum()),
                  speedup=t_np / t_ti)]
    ws = np.zeros(cfg.n_params)
    tp = TSHC(cfg)
    tp.plan(z0, 0.0, goal, pts, ws, 0, 0)
    t0 = time.perf_counter()
    a = tp.plan(z0, 0.0, goal, pts, ws, 0, 0)
    t_ti = time.perf_counter() - t0
    npl = TSHC(cfg.with_(backend="numpy"))
    t0 = time.perf_counter()
    b = npl.plan(z0, 0.0, goal, pts, ws, 0, 0)
    t_np = time.perf_counter() - t0
    rows.append(_meta(info, bench="numpy-plan", n=cfg.n, horizon=cfg.horizon, obstacles=len(pts),
                      nn=args.nn, lanes=cfg.lane_count, restarts=cfg.n_restarts, taichi_s=t_ti,
                      numpy_s=t_np, taichi_steps=a.work, numpy_steps=b.work,
                      speedup=t_np / t_ti, same_status=a.status == b.status))
    return rows


def closed_loop(args, info, experiment=None, seeds=None, early_exit=None) -> list[dict]:
    from nnsample.experiments.closed_loop import simulate
    from nnsample.nn.config import PlannerConfig
    from nnsample.world import scenarios

    name = experiment or args.experiment
    sc = scenarios.get(name)
    if getattr(args, "max_steps", None):
        sc = sc.with_(time_limit_s=args.max_steps * 0.1)
    ee = (not args.no_early_exit) if early_exit is None else early_exit
    cfg = PlannerConfig(n=args.n, horizon=args.horizon, lanes=args.lanes,
                        n_restarts=getattr(args, "restarts", 15), early_exit=ee,
                        layers=scenarios.nn_settings(name).get("layers", NETS[args.nn]),
                        collision=getattr(args, "collision", "swept"))
    # the C reference (no obstacle points) timed before and after, in the same run: the machine's
    # speed at the time, to which a tau_a can be related across sessions
    use_ref = not getattr(args, "no_reference", True) and info.arch == "cpu"
    ref0 = reference_c(cfg.n, cfg.horizon, False) if use_ref else None
    rows = []
    for seed in range(seeds or args.seeds):
        r = simulate(sc, cfg, seed=seed)
        df = r.steps.iloc[:-1]
        rows.append(_meta(info, bench="closed-loop", experiment=name, seed=seed, early_exit=ee,
                          n=cfg.n, horizon=cfg.horizon, restarts=cfg.n_restarts,
                          nn="-".join(map(str, cfg.layers)), lanes=cfg.lane_count,
                          obstacle_points=sc.n_obstacle_points, collision=cfg.collision,
                          steps=len(df), success=r.success, tau_a_mean_s=df.tau_a_s.mean(),
                          tau_a_median_s=df.tau_a_s.median(), tau_a_max_s=df.tau_a_s.max(),
                          work_mean=df.work.mean(), nominal_work=cfg.nominal_work,
                          work_fraction=df.work.mean() / cfg.nominal_work))
    ref1 = reference_c(cfg.n, cfg.horizon, False) if use_ref else None
    for row in rows:
        row.update(c_reference_before_steps_per_s=ref0, c_reference_after_steps_per_s=ref1)
    return rows


def near_path_points(scene: str, spacings: Sequence[float], traj: pd.DataFrame,
                     radius: float = 4.0) -> pd.DataFrame:
    """Where the CommonRoad scaling's time goes: for each spacing of the scene's shapes and road,
    the points the planner perceives per step along a recorded path (``traj``: x, y, phi, v, t),
    and those within ``radius`` m of the vehicle, which no exact prefilter can skip (a lane's
    chassis reaches them within a step or two).  Mean over the path's steps."""
    from nnsample.world import scenarios
    from nnsample.world.commonroad import CommonRoadPerception

    path, pid = scenarios.commonroad_spec(scene)
    rows = []
    for s in spacings:
        sc = scenarios.from_commonroad(path, pid, perception=CommonRoadPerception(spacing=s))
        total, near = [], []
        for r in traj.itertuples():
            pts = sc.perceive(np.array([r.x, r.y, r.phi, r.v]), r.t)
            total.append(len(pts))
            near.append(int((np.hypot(pts[:, 0] - r.x, pts[:, 1] - r.y) <= radius).sum()))
        rows.append(dict(experiment=scene, spacing=s, points_per_step=float(np.mean(total)),
                         within_radius_per_step=float(np.mean(near)), radius_m=radius))
    out = pd.DataFrame(rows)
    out["within_ratio"] = out["within_radius_per_step"] / out["within_radius_per_step"].iloc[0]
    return out


def obstacle_curve(args, info) -> list[dict]:
    """tau_a over whole closed loops of experiment 5 with ``m`` points of its lot
    (:func:`lot_outline`) for each ``m`` of ``--obstacles``, or of a CommonRoad scene with its
    shapes and road sampled every ``s`` m for each ``s`` of ``--spacing`` (``obstacle_points``:
    the points perceived at the start), interleaved over ``--rounds`` in this process so that
    the ratios to the first share the machine's state; tau_a is the mean over every control step
    of every seed and round."""
    import pandas as pd

    from nnsample.experiments.closed_loop import simulate
    from nnsample.nn.config import PlannerConfig
    from nnsample.nn.planner import NNPlanner
    from nnsample.nn.tshc import TSHC
    from nnsample.world import scenarios
    from nnsample.world.collision import GRID_CELL

    spacing = getattr(args, "spacing", None)
    cr = args.experiment.startswith(scenarios.COMMONROAD)
    if cr != (spacing is not None) or (not cr and args.experiment not in ("exp5-3wp",
                                                                               "exp5-2wp")):
        raise ValueError("bench scaling: --obstacles with --experiment exp5-3wp or exp5-2wp, or "
                         f"--spacing with --experiment commonroad:FILE; got {args.experiment!r}")
    if cr:
        from nnsample.world.commonroad import CommonRoadPerception

        path, pid = scenarios.commonroad_spec(args.experiment)
        knob, values = "spacing", spacing
        scenes = {s: scenarios.from_commonroad(path, pid, perception=CommonRoadPerception(spacing=s))
                  for s in values}
    else:
        base = scenarios.get(args.experiment)
        knob, values = "obstacles", args.obstacles
        scenes = {m: base.with_(obstacle_points=lot_outline(m)) for m in values}
    if args.max_steps:
        scenes = {k: v.with_(time_limit_s=args.max_steps * 0.1) for k, v in scenes.items()}
    cfg = PlannerConfig(n=args.n, horizon=args.horizon, lanes=args.lanes, layers=NETS[args.nn],
                        collision=getattr(args, "collision", "swept"))
    cell = None if args.no_prefilter else GRID_CELL
    runs: dict = {k: [] for k in values}
    planner = TSHC(cfg, scenes[values[0]].vehicle, point_cell=cell)
    for _ in range(args.rounds):
        for k in values:
            for seed in range(args.seeds):
                r = simulate(scenes[k], NNPlanner(cfg, tshc=planner), seed=seed)
                runs[k].append((r.success, r.steps.iloc[:-1]))
    rows, ref = [], None
    for k in values:
        df = pd.concat([d for _, d in runs[k]])
        tau = float(df.tau_a_s.mean())
        ref = tau if ref is None else ref
        sc = scenes[k]
        m = sc.n_obstacle_points
        rows.append(_meta(info, bench="scaling", knob=knob, value=k,
                          experiment=args.experiment, n=cfg.n, horizon=cfg.horizon,
                          obstacle_points=m, prefilter=cell is not None, collision=cfg.collision,
                          nn=args.nn, lanes=cfg.lane_count, seeds=args.seeds, rounds=args.rounds,
                          steps=len(df), solved=sum(ok for ok, _ in runs[k]),
                          tau_a_mean_s=tau, tau_a_median_s=float(df.tau_a_s.median()),
                          tau_a_ratio=tau / ref, work_mean=float(df.work.mean())))
    return rows


def scaling(args, info) -> list[dict]:
    """tau_a over the first ``--steps`` closed-loop steps of experiment 2 (NN-[5,2,2]) while one
    knob varies: n, H, extra static obstacle points (beside the road, never hit) and network;
    with ``--obstacles``, the obstacle curve of experiment 5 instead (:func:`obstacle_curve`)."""
    from nnsample.experiments.closed_loop import simulate
    from nnsample.nn.config import PlannerConfig
    from nnsample.world import scenarios

    if getattr(args, "obstacles", None) or getattr(args, "spacing", None):
        return obstacle_curve(args, info)

    base = scenarios.get("exp2-nn522")
    rows = []
    grid = ([("n", v) for v in (2560, 5120, 10240, 20480)]
            + [("horizon", v) for v in (50, 100, 200, 400)]
            + [("obstacles", v) for v in (0, 20, 100, 1000)]
            + [("nn", v) for v in NETS])
    for knob, val in grid:
        n = val if knob == "n" else args.n
        h = val if knob == "horizon" else args.horizon
        m = val if knob == "obstacles" else 0
        nn = val if knob == "nn" else "522"
        pts = np.column_stack([np.linspace(-10, 80, m), np.full(m, 30.0), np.zeros(m),
                               np.zeros(m)]) if m else None
        sc = base.with_(obstacle_points=pts, time_limit_s=args.steps * 0.1)
        cfg = PlannerConfig(n=n, horizon=h, lanes=args.lanes, layers=NETS[nn],
                            collision=getattr(args, "collision", "swept"))
        r = simulate(sc, cfg, seed=0)
        df = r.steps.iloc[:-1]
        rows.append(_meta(info, bench="scaling", knob=knob, value=val, n=n, horizon=h,
                          obstacle_points=m, collision=cfg.collision, nn=nn,
                          lanes=cfg.lane_count, steps=len(df),
                          tau_a_mean_s=df.tau_a_s.mean(), tau_a_median_s=df.tau_a_s.median(),
                          work_fraction=df.work.mean() / cfg.nominal_work))
    return rows


def profile(args, info) -> list[dict]:
    """The per-step profile (:mod:`nnsample.experiments.profile`) of closed loops of an
    experiment at the paper's hyperparameters (its own NN settings, as ``run`` runs it): one row
    per control step, ``--per-step``, or one summary row per seed."""
    from nnsample.experiments import profile as prof
    from nnsample.nn.config import PlannerConfig
    from nnsample.world import scenarios

    name = args.experiment
    sc = scenarios.get(name)
    if getattr(args, "max_steps", None):
        sc = sc.with_(time_limit_s=args.max_steps * sc.problem.ts)
    cfg = scenarios.nn_config(name, PlannerConfig(lanes=args.lanes))
    rows = []
    for seed in range(args.seeds):
        steps, _ = prof.profile(sc, cfg, seed)
        meta = _meta(info, bench="profile", experiment=name, seed=seed, n=cfg.n,
                     horizon=cfg.horizon, restarts=cfg.n_restarts,
                     nn="-".join(map(str, cfg.layers)), lanes=cfg.lane_count)
        if getattr(args, "per_step", False):
            rows += [dict(meta, **r) for r in steps.to_dict("records")]
        else:
            rows.append(dict(meta, **prof.summary(steps)))
    return rows


def compile_bench(args, info) -> list[dict]:
    """Cold compile seconds of one kernel variant under each option of
    :data:`nnsample.experiments.compile_time.OPTIONS` (nnsample's first; ``--fast-math``:
    ``FAST_OPTIONS``), and whether its results stay identical to the first option's."""
    from nnsample.experiments import compile_time

    fields = dict(layers=NETS[args.nn], collision=args.collision)
    if args.lanes:
        fields["lanes"] = args.lanes
    opts = compile_time.FAST_OPTIONS if args.fast_math else compile_time.OPTIONS
    return [_meta(info, bench="compile", **r) for r in compile_time.measure(fields, opts)]


def main(args) -> int:
    info = _init(args)
    cmd = args.bench_cmd
    if cmd == "all":
        out = Path(args.out)
        from nnsample.experiments.store import check_out_dir

        check_out_dir(out)
        ns = argparse.Namespace(n=20480, horizon=200, lanes=8, nn="522", arch=args.arch,
                                threads=args.threads, reps=5, no_reference=False, restarts=15,
                                seeds=1, no_early_exit=False, steps=10 if args.quick else 15,
                                max_steps=20 if args.quick else 60)
        if not args.skip_kernel:
            for m in (0, 20):
                for lanes in (1, 4, 8, 16):
                    ns.obstacles, ns.lanes = m, lanes
                    _emit(kernel(ns, info), out / "kernel.csv")
            ns.lanes, ns.obstacles = None, 20
            _emit(numpy_bench(ns, info), out / "numpy.csv")
        ns.lanes = None
        if args.only_kernel:
            return 0
        for exp in ("exp2-nn522", "exp1", "exp3-explicit", "exp5-3wp"):
            for ee in (True, False) if exp in ("exp2-nn522", "exp1") else (True,):
                _emit(closed_loop(ns, info, experiment=exp, early_exit=ee), out / "closed_loop.csv")
        _emit(scaling(ns, info), out / "scaling.csv")
        return 0
    fn = {"kernel": kernel, "numpy": numpy_bench, "closed-loop": closed_loop,
          "scaling": scaling, "profile": profile, "compile": compile_bench}[cmd]
    if getattr(args, "out", None) is not None:
        from nnsample.experiments.store import check_out_dir

        check_out_dir(Path(args.out).parent)
    _emit(fn(args, info), args.out)
    return 0
