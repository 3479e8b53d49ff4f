"""TSHC: Taichi against the NumPy twin, early termination is exact, determinism."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nnsample as ns
from nnsample.nn.config import STAGE6
from nnsample.nn.rollout import REACHED, speed_sum_bound

PY = sys.executable


@pytest.mark.parametrize("tie", ["index", "length"])
def test_plan_taichi_equals_numpy(ti_cpu, tie):
    # kappa = 1/s: an instance whose three batches are decided clear of float32 rounding.  With
    # today's 2/s, restart 3's candidates (the kernel's draws within ~1e-6 of the twin's: cephes
    # exp/log against libm) reach at steps 45 and 47 respectively on one candidate and the winners
    # part; that is the float32/float64 divergence of a 4.7 s rollout, not a kernel difference
    # (the same candidates rolled out by both backends reach, tests/test_kernels.py)
    cfg = ns.PlannerConfig(n=200, n_restarts=3, reach_tie=tie, **STAGE6)
    sc = ns.scenarios.get("exp5-3wp")
    z = sc.mission.start
    pts = sc.perceive(z, 0.0)
    args = (z, 0.0, sc.mission.waypoints[0], pts, np.zeros(18), 3, 0)
    a = ns.TSHC(cfg).plan(*args)
    b = ns.TSHC(cfg.with_(backend="numpy")).plan(*args)
    assert a.status == b.status
    assert [k >> 60 for k in a.keys] == [k >> 60 for k in b.keys]
    assert np.allclose(a.theta, b.theta, atol=1e-5)


@pytest.mark.parametrize("name", ["exp1", "exp5-3wp"])
def test_carried_incumbent_key_is_its_rollout(ti_cpu, name):
    """The incumbent is rolled out once per control step; later batches take its key from the
    last winner. That key must be what rolling theta* out again from the same state gives."""
    from nnsample.nn.rollout import INDEX_BITS
    from nnsample.nn.tshc import rollout_taichi

    sc = ns.scenarios.get(name)
    cfg = ns.PlannerConfig(n=256, n_restarts=5)
    z, goal = np.asarray(sc.mission.start, float), sc.mission.waypoints[0]
    pts = sc.perceive(z, 0.0)
    theta = np.zeros(cfg.n_params, np.float32)
    for step in range(3):  # a few control steps from the start, warm-started
        res = ns.TSHC(cfg).plan(z, 0.0, goal, pts, theta, 5, step)
        again = rollout_taichi(res.theta[None], z, 0.0, goal, pts, cfg)
        mask = ~((1 << INDEX_BITS) - 1)
        assert (int(again.key[0]) & mask) == (res.keys[-1] & mask)
        assert again.status[0] == res.status
        theta = res.theta


@settings(max_examples=300, deadline=None)
@given(st.floats(0, 30), st.floats(0.01, 20), st.integers(0, 200), st.floats(0.05, 2.0),
       st.integers(0, 2**31 - 1))
def test_speed_sum_bound_is_the_tent_and_safe(a, b, m, du, seed):
    """The prune's speed-sum bound equals the tent sum, never exceeds the plain bound, and bounds
    every speed profile that can reach (|v_j| <= b at some j <= m) from |v_0| = a."""
    k = np.arange(m)
    tent = np.minimum(a + k * du, b + (m - k) * du).sum()
    got = float(speed_sum_bound(np.array([a]), b, m, du)[0])
    assert got == pytest.approx(tent, rel=1e-12, abs=1e-9)
    assert got <= m * a + du * m * (m - 1) / 2 + 1e-9
    if m == 0:
        return
    r = np.random.default_rng(seed)
    j = int(r.integers(1, m + 1))  # reach step; the profile runs back from |v_j| <= b
    v = np.empty(j + 1)
    v[0] = a * r.choice([-1.0, 1.0])
    for i in range(j):  # steps of at most du, steered to end within b
        lo = max(v[i] - du, -b - (j - i - 1) * du)
        hi = min(v[i] + du, b + (j - i - 1) * du)
        if lo > hi:  # a cannot come down to b in time: such a candidate is pruned by speed
            return
        v[i + 1] = r.uniform(lo, hi) if r.random() < 0.5 else (hi if r.random() < 0.5 else lo)
    assert abs(v[j]) <= b + 1e-9
    assert np.abs(v[:j]).sum() <= got + 1e-9


@pytest.mark.parametrize("name,seed,tie", [("exp1", 0, "index"), ("exp1", 3, "index"),
                                           ("exp2-nn522", 1, "index"), ("exp5-2wp", 2, "index"),
                                           ("exp2-nn522", 1, "length"), ("exp5-2wp", 2, "length")])
def test_early_exit_changes_nothing(ti_cpu, name, seed, tie):
    """theta* at every control step and the whole closed loop are identical without early exit."""
    sc = ns.scenarios.get(name)
    sc = sc.with_(time_limit_s=min(sc.time_limit_s, 3.0))
    cfg = ns.PlannerConfig(n=256, n_restarts=4, reach_tie=tie)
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
    from nnsample.nn.tshc import TSHC
    from nnsample.nn import rng
    cfg = ns.PlannerConfig(n=500, n_restarts=2)
    e = TSHC(cfg).engine
    e.theta_inc.from_numpy(np.linspace(-1, 1, 18).astype(np.float32))
    prm = e.params(np.zeros(4), 0.0, np.array([0, 0, 3.14159, 0]))
    e.generate(prm, rng.step_key(1, 2, 3), cfg.n)
    sc = ns.scenarios.get("exp1").with_(time_limit_s=1.5)
    r = ns.simulate(sc, cfg, seed=1)
    np.save(sys.argv[2], e.cand.to_numpy()[:, :cfg.n])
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
    r = ns.TSHC(cfg).plan(sc.mission.start, 0.0, sc.mission.waypoints[0], np.zeros((0, 4)),
                             np.zeros(18), 0, 0)
    assert len(r.keys) == 3 and r.status in (REACHED, 1)
