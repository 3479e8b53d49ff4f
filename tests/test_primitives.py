"""Offline-encoded motion primitives (nnsample.nn.primitives): the multi-task ranking, the
committed library against its certificates, the warm-start rule on both backends, and the
option in the closed loop."""

import numpy as np
import pandas as pd
import pytest

import nnsample as ns
from nnsample.common import units
from nnsample.nn import primitives as P
from nnsample.nn.config import LEGACY_FIELDS
from nnsample.nn.planner import NNPlanner
from nnsample.nn.rollout import COLLIDED, FREE, REACHED
from nnsample.nn.tshc import TSHC
from nnsample.planning.contract import Observation

VP = ns.VehicleParams()
CERTS = P.DATA / "certificates.csv"


def certified(split: str = "train") -> pd.DataFrame:
    c = pd.read_csv(CERTS)
    return c[(c["variant"] == "library") & (c["split"] == split) & c["reached"]
             & c["collision_free"]]


def task(name: str) -> P.Task:
    return next(t for t in P.TASKS + P.HELD_OUT if t.name == name)


def test_option_is_off_by_default_and_checked():
    assert ns.PlannerConfig().primitives == "off"
    assert LEGACY_FIELDS["primitives"] == "off"  # old run.json files load as off
    with pytest.raises(ValueError, match="primitives"):
        ns.PlannerConfig(primitives="yes")


def test_task_set_covers_the_situations_and_speeds():
    kinds = {t.kind for t in P.TASKS}
    assert kinds == set(P.CLUSTERS)
    speeds = [t.v0 / units.KMH for t in P.TASKS]
    assert min(speeds) == 0 and max(speeds) == pytest.approx(60)
    assert {t.split for t in P.HELD_OUT} == {"heldout"}
    assert not {t.name for t in P.TASKS} & {t.name for t in P.HELD_OUT}
    # the bay's points, seen from the start of the reverse leg, lie behind the vehicle
    rev = task("bay-reverse-in")
    assert rev.goal[0] == pytest.approx(-5.0) and (rev.points[:, 0] < 1.0).mean() > 0.5


def test_multi_task_order_is_the_sparse_reward():
    # tasks x candidates: candidate 2 reaches both, 1 reaches one early, 0 (the incumbent) ties 3
    st = np.array([[FREE, REACHED, REACHED, FREE], [FREE, FREE, REACHED, FREE]])
    va = np.array([[0.5, 10.0, 150.0, 0.5], [0.2, 0.1, 190.0, 0.2]])
    order = P.multi_task_order(st, va, reach_quantum=20)
    assert list(order[:3]) == [2, 1, 0]  # most reached first; ties keep the lower index
    col = np.array([[COLLIDED, FREE]])
    assert list(P.multi_task_order(col, np.array([[5.0, 9.0]]), 20)) == [1, 0]


def test_committed_library_reproduces_its_certificates():
    lib = P.default_library()
    assert lib.layers == (5, 2, 2) and set(lib.names) == set(P.CLUSTERS)
    cfg = ns.PlannerConfig(backend="numpy")
    rows = certified()
    assert len(rows) >= 8  # most training tasks are certified
    for _, row in rows.groupby("kind").head(1).iterrows():  # one task of each certified kind
        df = P.open_loop(lib.entry(row["entry"]), task(row["task"]), cfg)
        assert len(df) - 1 == row["reach_step"], row["task"]


def _tshc(backend: str, n: int = 8) -> TSHC:
    return TSHC(ns.PlannerConfig(n=n, n_restarts=1, backend=backend), VP)


@pytest.mark.parametrize("backend", ["numpy", "taichi"])
def test_rule_picks_the_entry_that_reaches(backend, request):
    if backend == "taichi":
        request.getfixturevalue("ti_cpu")
    lib = P.default_library()
    row = certified().iloc[0]
    t = task(row["task"])
    good = lib.entry(row["entry"])
    zero = np.zeros(lib.thetas.shape[1], np.float32)
    bad = P.Library(lib.layers, ("zero", "good"), np.vstack([zero, good]))
    tshc = _tshc(backend)
    theta, idx, work = bad.choose(tshc, t.start, 0.0, t.goal_array, t.points, zero)
    assert idx == 1 and np.array_equal(theta, good) and work > 0
    # a warm start that ranks as well as the entry keeps the warm start (ties to theta*)
    theta, idx, _ = bad.choose(tshc, t.start, 0.0, t.goal_array, t.points, good)
    assert idx == -1 and np.array_equal(theta, good)
    keys, _ = P.rank_keys(tshc, np.vstack([zero, good]), t.start, 0.0, t.goal_array, t.points)
    assert keys[1] >> 60 == REACHED and keys[0] > keys[1]


@pytest.mark.parametrize("backend", ["numpy", "taichi"])
def test_planner_warm_starts_from_the_library(backend, request):
    if backend == "taichi":
        request.getfixturevalue("ti_cpu")
    row = certified().iloc[0]
    t = task(row["task"])
    sc = t.scenario()
    obs = Observation(0, t.start, np.array([0.0, VP.a_idle]), 0, t.goal_array,
                      np.asarray(t.points, float).reshape(-1, 4))
    reports = {}
    for mode in ("off", "library"):
        pl = NNPlanner(ns.PlannerConfig(n=2, n_restarts=1, backend=backend, primitives=mode))
        pl.reset(sc.problem, VP, seed=0)
        _a, rep = pl.act(obs)
        reports[mode] = (rep, list(pl.choices))
    assert reports["library"][0].reached_in_prediction
    assert reports["library"][1] == [P.default_library().names.index(row["entry"])]
    assert not reports["off"][0].reached_in_prediction and reports["off"][1] == []
    assert reports["library"][0].work > reports["off"][0].work  # the rule's rollouts count


def test_library_must_match_the_network():
    pl = NNPlanner(ns.PlannerConfig(layers=(5, 10, 2), primitives="library", backend="numpy"))
    with pytest.raises(ValueError, match="layers"):
        pl.reset(ns.scenarios.get("exp1").problem, VP, seed=0)
    with pytest.raises(ValueError, match="Library.thetas"):
        P.Library((5, 2, 2), ("a",), np.zeros((1, 5)))


def test_closed_loop_with_primitives_numpy():
    """A certified lane task in the closed loop with almost no sampling: the library's entry
    carries it to the goal."""
    row = certified().query("kind == 'road'").iloc[0]
    sc = task(row["task"]).scenario()
    cfg = ns.PlannerConfig(n=2, n_restarts=1, backend="numpy", primitives="library")
    res = ns.simulate(sc, cfg, seed=0)
    assert res.success and res.steps["reached_in_prediction"].iloc[:-1].all()


def test_a_stored_library_run_replays(ti_cpu, tmp_path):
    """A closed loop with primitives="library" at the paper's n, stored and replayed bit for bit
    from its run.json (the committed library both times).  The committed sweep under
    ``data/primitives/runs/`` was recorded before the kernels went IEEE (fast math: its replay
    depends on the CPU; docs/reproducibility.md), so the run here is recorded afresh."""
    from nnsample.experiments import replay, runner

    d = runner.run_experiment("exp2-nn522", seeds=1, out=tmp_path, progress=False,
                              overrides=dict(n_restarts=3, primitives="library"),
                              time_limit_s=0.5)
    ok, msg = replay.replay(d, 0)
    assert ok, msg
