"""Where a control step's time goes: a per-step profile of the NN sampler's closed loop.

Every launch of the rollout kernel (:meth:`nnsample.nn.engine.RolloutEngine.roll`) is timed, and
after it (outside the timed span) the per-candidate results are read back to measure

* the kernel's share of tau_a, and within it the drawing of the candidates (timed on a second
  engine of the same kernels: the same ``n`` draws, the median of a few launches) and the
  rollouts; the rest of tau_a is the host (Python, the obstacle upload, the warm start, the
  applied control) and the launches' overhead;
* the lane occupancy: a lane group of ``L`` candidates runs until its last lane stops, so
  ``sum(steps) / sum over groups of L * max(steps)`` is the share of SIMD lanes doing live work;
* what grouping could gain: the occupancy if the candidates were grouped by their sigma (drawn
  before the rollout, and a predictor of how long a rollout lives: a wide perturbation stops
  early), and 1 for groups sorted by the steps themselves (repacking live lanes);
* what ends each candidate, and at which horizon step: it reaches the goal; it collides (an
  obstacle point, the virtual velocity constraint or the speed bounds); it is pruned by the
  reachability tent before the batch's bound; it is cut at the bound (the end of the
  incumbent's arrival bin); or it runs the whole horizon.

The instrumentation's own time (reading the results back) is measured and taken out of the
host's share.  Speed only: nothing here is asserted by a test.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
import pandas as pd

from nnsample.nn import rng
from nnsample.nn.rollout import COLLIDED, FREE, PRUNED, REACHED

#: the ways a candidate's rollout ends, in the order the profile reports them
ENDS = ("reached", "collided", "tent", "bound", "horizon")


def _ends(status: np.ndarray, steps: np.ndarray, bound: int, horizon: int) -> dict:
    """Counts and mean stop step of each way a rollout ends (``ENDS``)."""
    last = min(bound, horizon)
    kinds = {
        "reached": status == REACHED,
        "collided": status == COLLIDED,
        "tent": (status == PRUNED) & (steps < last),
        "bound": (status == PRUNED) & (steps >= last),
        "horizon": status == FREE,
    }
    out = {}
    for k, m in kinds.items():
        out[f"n_{k}"] = int(m.sum())
        out[f"step_{k}"] = float(steps[m].mean()) if m.any() else np.nan
    return out


def occupancy(steps: np.ndarray, lanes: int) -> tuple[int, int]:
    """(live lane-steps, lane-steps the groups ran) of consecutive groups of ``lanes``."""
    s = np.asarray(steps, dtype=np.int64)
    pad = (-len(s)) % lanes
    g = np.concatenate([s, np.zeros(pad, np.int64)]).reshape(-1, lanes)
    return int(s.sum()), int(lanes * g.max(axis=1).sum())


class _Timed:
    """Wraps one engine's ``roll``: times each launch, then reads back what the profile needs."""

    def __init__(self, engine) -> None:
        self.engine, self.roll = engine, engine.roll
        self.lanes, self.horizon = engine.config.lane_count, engine.config.horizon
        self.launches: list[dict] = []
        self.overhead = 0.0
        self.key = 0  # the key of the batch being rolled out (drawn by an earlier launch)

    def __call__(self, prm, m, first, count, bound, init_key, gen_n=0, gen_key=0, commit_idx=-1,
                 horizon=None):
        t0 = time.perf_counter()
        best, work = self.roll(prm, m, first, count, bound, init_key, gen_n, gen_key, commit_idx,
                               horizon)
        t1 = time.perf_counter()
        e = self.engine
        if gen_n > 0:
            self.key = gen_key
        sl = slice(first, first + count)
        steps = e.steps.to_numpy()[sl]
        live, ran = occupancy(steps, self.lanes)
        cfg = e.config
        sig = rng.sigma(self.key, np.arange(first, first + count, dtype=np.uint64), cfg.n_params,
                        *cfg.sigma_bounds)
        _, ran_sigma = occupancy(steps[np.argsort(sig, kind="stable")], self.lanes)
        row = dict(seconds=t1 - t0, first=first, count=count, bound=bound, gen_n=gen_n,
                   points=m, work=work, live_lane_steps=live, lane_steps=ran,
                   lane_steps_by_sigma=ran_sigma,
                   **_ends(e.status.to_numpy()[sl], steps, bound,
                           self.horizon if horizon is None else horizon))
        self.launches.append(row)
        self.overhead += time.perf_counter() - t1
        return best, work


def generation_seconds(config, vehicle, reps: int = 5) -> float:
    """Median seconds of drawing ``config.n`` candidates (the ``generate`` kernel) on an engine
    of its own, so that the planner's buffers are untouched."""
    from nnsample.nn.engine import RolloutEngine

    e = RolloutEngine(config, vehicle, config.n)
    e.warmup(notice_after_s=float("inf"))
    prm = e.params(np.zeros(4), 0.0, np.array([10.0, 0.0, 0.0, 0.0]))
    e.generate(prm, 1, config.n)
    times = []
    for r in range(reps):
        t0 = time.perf_counter()
        e.generate(prm, 2 + r, config.n)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def profile(scenario, config, seed: int = 0) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run one closed loop of ``scenario`` with ``config`` and profile every control step.

    Returns (steps, launches): one row per control step (tau_a and its shares, the work, the
    lane occupancy, the candidates by how their rollouts ended) and one per kernel launch."""
    from nnsample.experiments.closed_loop import simulate
    from nnsample.nn.planner import NNPlanner
    from nnsample.nn.tshc import TSHC
    from nnsample.planning.contract import adopt

    cfg = adopt(config, scenario.problem)
    tshc = TSHC(cfg, scenario.vehicle)
    timed = _Timed(tshc.engine)
    tshc.engine.roll = timed
    t_gen = generation_seconds(cfg, scenario.vehicle)
    marks = []  # (index of the step's first launch, instrumentation seconds before it)
    plan = tshc.plan

    def plan_marked(*a, **k):
        marks.append((len(timed.launches), timed.overhead))
        return plan(*a, **k)

    tshc.plan = plan_marked
    res = simulate(scenario, NNPlanner(cfg, tshc=tshc), seed=seed)
    if not timed.launches:
        raise RuntimeError("the closed loop rebuilt the planner: the profile saw no launches")
    steps = res.steps.iloc[: len(marks)].reset_index(drop=True)
    launches = pd.DataFrame(timed.launches)
    bounds = [m[0] for m in marks] + [len(launches)]
    over = [m[1] for m in marks] + [timed.overhead]
    rows = []
    for t in range(len(marks)):
        ls = launches.iloc[bounds[t]: bounds[t + 1]]
        kernel_s = float(ls.seconds.sum())
        gen_s = t_gen * int((ls.gen_n > 0).sum())
        tau = float(steps.tau_a_s[t]) - (over[t + 1] - over[t])
        row = dict(step=t, tau_a_s=tau, kernel_s=kernel_s, generate_s=gen_s,
                   rollout_s=kernel_s - gen_s, host_s=tau - kernel_s, launches=len(ls),
                   work=int(ls.work.sum()),
                   lane_occupancy=float(ls.live_lane_steps.sum() / max(ls.lane_steps.sum(), 1)),
                   occupancy_by_sigma=float(ls.live_lane_steps.sum()
                                            / max(ls.lane_steps_by_sigma.sum(), 1)),
                   rollout_steps_per_s=float(ls.work.sum() / max(kernel_s - gen_s, 1e-12)),
                   points=int(ls.points.max()) if len(ls) else 0)
        for k in ENDS:
            row[f"n_{k}"] = int(ls[f"n_{k}"].sum())
        rows.append(row)
    launches.insert(0, "step", np.repeat(np.arange(len(marks)), np.diff(bounds)))
    return pd.DataFrame(rows), launches


def summary(steps: pd.DataFrame) -> dict:
    """Means over a profile's control steps; the shares are of the mean tau_a."""
    tau = steps.tau_a_s.mean()
    out = dict(steps=len(steps), tau_a_mean_s=tau,
               kernel_share=steps.kernel_s.mean() / tau,
               generate_share=steps.generate_s.mean() / tau,
               rollout_share=steps.rollout_s.mean() / tau,
               host_share=steps.host_s.mean() / tau,
               work_mean=steps.work.mean(),
               lane_occupancy=float(np.average(steps.lane_occupancy, weights=steps.work)),
               occupancy_by_sigma=float(np.average(steps.occupancy_by_sigma, weights=steps.work)),
               rollout_steps_per_s=steps.work.sum() / steps.rollout_s.sum())
    total = sum(steps[f"n_{k}"].sum() for k in ENDS)
    for k in ENDS:
        out[f"share_{k}"] = steps[f"n_{k}"].sum() / max(total, 1)
    return out
