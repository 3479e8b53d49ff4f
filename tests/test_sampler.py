"""TSHC: Taichi against the NumPy twin, early termination is exact, determinism."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import nnsample as ns
from nnsample.rollout import REACHED

PY = sys.executable


def test_plan_taichi_equals_numpy(ti_cpu):
    cfg = ns.PlannerConfig(n=200, n_restarts=3)
    sc = ns.scenarios.get("exp5-3wp")
    z = sc.mission.start
    pts = sc.perceive(z, 0.0)
    args = (z, 0.0, sc.mission.waypoints[0], pts, np.zeros(18), 3, 0)
    a = ns.Planner(cfg).plan(*args)
    b = ns.Planner(cfg.with_(backend="numpy")).plan(*args)
    assert a.status == b.status
    assert [k >> 60 for k in a.keys] == [k >> 60 for k in b.keys]
    assert np.allclose(a.theta, b.theta, atol=1e-5)


@pytest.mark.parametrize("name,seed", [("exp1", 0), ("exp1", 3), ("exp2-nn522", 1), ("exp5-2wp", 2)])
def test_early_exit_changes_nothing(ti_cpu, name, seed):
    """theta* at every control step and the whole closed loop are identical without early exit."""
    sc = ns.scenarios.get(name)
    sc = sc.with_(time_limit_s=min(sc.time_limit_s, 3.0))
    cfg = ns.PlannerConfig(n=256, n_restarts=4)
    a = ns.simulate(sc, cfg, seed=seed)
    b = ns.simulate(sc, cfg.with_(early_exit=False), seed=seed)
    cols = ["x", "y", "phi", "v", "a0", "a1", "waypoint", "plan_status", "plan_value"]
    assert a.steps[cols].equals(b.steps[cols])
    assert (a.steps["work"].iloc[:-1] <= b.steps["work"].iloc[:-1]).all()
    if (a.steps["plan_status"] == "reached").any():
        assert a.steps["work"].sum() < b.steps["work"].sum()


def test_same_seed_same_trajectory(ti_cpu):
    sc = ns.scenarios.get("exp1").with_(time_limit_s=2.0)
    cfg = ns.PlannerConfig(n=128, n_restarts=3)
    a = ns.simulate(sc, cfg, seed=4)
    b = ns.simulate(sc, cfg, seed=4)
    c = ns.simulate(sc, cfg, seed=5)
    cols = ["x", "y", "phi", "v", "a0", "a1"]
    assert a.steps[cols].equals(b.steps[cols])
    assert not a.steps[cols].equals(c.steps[cols])


_THREADS = textwrap.dedent("""
    import sys, numpy as np, nnsample as ns
    ns.init(arch="cpu", threads=int(sys.argv[1]))
    from nnsample.sampler import Planner
    from nnsample import rng
    cfg = ns.PlannerConfig(n=500, n_restarts=2)
    p = Planner(cfg)
    p.theta_inc.from_numpy(np.linspace(-1, 1, 18).astype(np.float32))
    prm = p.prm(np.zeros(4), 0.0, np.array([0, 0, 3.14159, 0]))
    p.k["generate"](p.cand, p.theta_inc, prm, np.uint32(rng.step_key(1, 2, 3)), cfg.n, -1)
    sc = ns.scenarios.get("exp1").with_(time_limit_s=1.5)
    r = ns.simulate(sc, cfg, seed=1)
    np.save(sys.argv[2], p.cand.to_numpy())
    r.steps[["x", "y", "phi", "v", "a0", "a1"]].to_csv(sys.argv[3], index=False)
""")


def test_one_and_two_threads_identical(tmp_path):
    script = tmp_path / "t.py"
    script.write_text(_THREADS)
    env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON")
    out = {}
    for th in (1, 2):
        c, t = tmp_path / f"c{th}.npy", tmp_path / f"t{th}.csv"
        subprocess.run([PY, str(script), str(th), str(c), str(t)], check=True, env=env,
                       capture_output=True)
        out[th] = (np.load(c), t.read_bytes())
    assert np.array_equal(out[1][0], out[2][0])
    assert out[1][1] == out[2][1]


def test_independent_restarts_option(ti_cpu):
    cfg = ns.PlannerConfig(n=128, n_restarts=3, restart_init="independent")
    sc = ns.scenarios.get("exp2-nn522")
    r = ns.Planner(cfg).plan(sc.mission.start, 0.0, sc.mission.waypoints[0], np.zeros((0, 4)),
                             np.zeros(18), 0, 0)
    assert len(r.keys) == 3 and r.status in (REACHED, 1)
