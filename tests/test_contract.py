"""The planning contract: every online planner through the one closed loop, committed runs of
each planner replayed bit for bit."""

import json
import re

import numpy as np
import pandas as pd
import pytest

import nnsample as ns
from nnsample import planning
from nnsample.common.paths import REPO
from nnsample.experiments import registry as planners  # noqa: E402
from nnsample.experiments import replay
from nnsample.experiments.closed_loop import simulate
from nnsample.nn.planner import NNPlanner
from nnsample.nn.runtime import cpu_model
from nnsample.planning.contract import Observation, Report
from nnsample.world.mission import Problem
from nnsample.world.model import brake_control

pytest.importorskip("pytorch_mppi")

from nnsample.baselines.mppi import MPPIConfig, MPPIPlanner  # noqa: E402


class Brake:
    """The smallest online planner: hold the steering, brake to standstill."""

    name = "brake"
    config = None

    def reset(self, problem: Problem, vehicle, seed: int) -> None:
        self.problem, self.vehicle = problem, vehicle

    def act(self, obs: Observation):
        a = brake_control(obs.z, obs.a_prev, self.vehicle, self.problem.ts)
        return a, Report(False, False, "free", 0.0, 0)


def test_planners_implement_the_contract():
    for p in (NNPlanner(), MPPIPlanner(), Brake()):
        assert isinstance(p, planning.OnlinePlanner)
    assert isinstance(planners.make("nn"), NNPlanner)
    assert isinstance(planners.make("mppi"), MPPIPlanner)
    with pytest.raises(ValueError, match="planner must be one of"):
        planners.make("rrt*")


def test_any_online_planner_runs_in_the_one_closed_loop():
    sc = ns.scenarios.get("exp2-nn522").with_(time_limit_s=3.0)
    r = simulate(sc, Brake(), seed=0)
    assert r.planner == "brake" and len(r.steps) == 31 and not r.success
    v = r.steps["v"].to_numpy()
    assert v[0] > 13 and np.all(np.diff(v) <= 1e-12) and abs(v[-1]) < 1e-9  # 50 km/h to a stop
    assert np.all(r.steps["a0"].iloc[:-1] == 0.0)  # steering held


def test_a_config_means_the_nn_planner(ti_cpu):
    sc = ns.scenarios.get("exp1").with_(time_limit_s=0.5)
    cfg = ns.PlannerConfig(n=256, n_restarts=2)
    a = simulate(sc, cfg, seed=3)
    b = simulate(sc, NNPlanner(cfg), seed=3)
    assert a.planner == b.planner == "nn" and a.steps.drop(columns="tau_a_s").equals(
        b.steps.drop(columns="tau_a_s"))


def test_a_planner_predicts_with_the_problems_tolerances():
    sc = ns.scenarios.get("exp1")
    tight = ns.Tolerances(xi=0.5)
    with pytest.raises(ValueError, match=r"PlannerConfig.tolerances .* differs from the problem"):
        NNPlanner(ns.PlannerConfig(tolerances=tight)).reset(sc.problem, sc.vehicle, 0)
    p = MPPIPlanner(MPPIConfig(K=8, horizon=5))
    p.reset(sc.with_(tolerances=tight).problem, sc.vehicle, 0)
    assert p.config.tolerances == tight


@pytest.mark.parametrize("run, steps", [
    ("exp5-3wp", 12),  # the NN sampler at the paper's hyperparameters, static points
    ("exp3-explicit", 8),  # moving points and road bounds
    ("commonroad-ZAM_Tutorial-1_1_T-1", 8),  # a CommonRoad scene
    ("exp2-nn5102", 8),  # a network the experiment prescribes (scenarios.nn_config)
    ("mppi/equal-time/exp5-3wp", 6),  # the tuned MPPI peer (KMPPI)
])
def test_committed_runs_replay_bit_for_bit(ti_cpu, run, steps):
    d = REPO / "data" / run
    ok, msg = replay.replay(d, 0, steps=steps)
    other_cpu = replay.recorded_on(json.loads((d / "run.json").read_text())) != cpu_model()
    if not ok and run.startswith("mppi/") and other_cpu:
        # MPPI runs through torch, whose CPU kernels pick their SIMD paths by CPU: recorded on
        # another CPU it agrees to float32 rounding, not bit for bit (the NN sampler's host
        # arithmetic is CPU-independent, nnsample.common.hostmath, so its runs must replay exactly)
        assert float(re.search(r"max \|difference\| (\S+);", msg).group(1)) < 1e-5, msg
        return
    assert ok, msg
    assert msg == f"seed 0: identical ({steps} records)"


@pytest.mark.parametrize("planner, space, seed", [
    ("RRTConnect", "reedsshepp", 0),  # a geometric planner
    ("RRT", "control", 5),  # control RRT, a seed it solves
    ("SST", "control", 7),
])
def test_committed_rrt_paths_rerun_from_their_seeds(planner, space, seed):
    pytest.importorskip("ompl")
    from nnsample.baselines.rrt import RRTPlanner
    from nnsample.experiments.rrt.protocol import group_name
    from nnsample.experiments.store import record_path

    stored = pd.read_csv(record_path(REPO / "data" / "rrt" / "exp1", seed,
                                     group_name(planner, space)).with_suffix(".csv"))
    p = RRTPlanner(planner=planner, space=space)
    assert isinstance(p, planning.OfflinePlanner) and not isinstance(p, planning.OnlinePlanner)
    r = p.plan(ns.scenarios.get("exp1"), seed)
    assert r.planner == f"rrt:{planner}/{space}" and r.success and len(r.steps) == len(stored)
    cols = ["t", "x", "y", "phi", "v", "a0", "a1"]
    got, want = r.steps[cols].to_numpy(float), stored[cols].to_numpy(float)
    assert np.allclose(got, want, rtol=0, atol=1e-5, equal_nan=True)  # the records: 5 decimals
    assert (r.steps["waypoint"].to_numpy() == stored["waypoint"].to_numpy()).all()


def test_a_scenario_is_the_world_and_a_problem_the_network_is_the_experiments(tmp_path):
    """Experiment 2's networks live in the experiment definition, not on the Scenario; ``run``
    builds the config every committed run of it was made with."""
    import shutil
    from dataclasses import fields

    from nnsample.experiments import store
    from nnsample.world import scenarios

    assert "layers" not in {f.name for f in fields(ns.Scenario)}
    assert scenarios.nn_settings("exp1") == {} and scenarios.nn_settings("commonroad:x.xml") == {}
    with pytest.raises(ValueError, match="exp9"):
        scenarios.nn_settings("exp9")
    cfg = ns.PlannerConfig(n=512)
    for name, layers in [("exp2-nn522", (5, 2, 2)), ("exp2-nn5102", (5, 10, 2)),
                         ("exp2-nn510102", (5, 10, 10, 2)), ("exp2-nn522-25m", (5, 2, 2))]:
        ex = scenarios.experiment(name)
        assert ex.scenario.name == name and ex.nn == {"layers": layers}
        assert scenarios.nn_config(name, cfg) == ex.nn_config(cfg) == cfg.with_(layers=layers)
        src = REPO / "data" / name  # the committed run: the same settings, nothing left to run
        dst = tmp_path / name
        (dst / "seeds").mkdir(parents=True)
        shutil.copy(src / "run.json", dst / "run.json")
        for js in (src / "seeds").glob("seed_*.json"):
            shutil.copy(js, dst / "seeds" / js.name)
        seeds = json.loads((src / "run.json").read_text())["settings"]["seeds"]
        plan = store.prepare_run(name, seeds=seeds, out=tmp_path, here=False)
        assert plan.cfg.layers == layers and plan.todo == []
    # --set layers overrides the experiment's network, as before
    plan = store.prepare_run("exp2-nn5102", seeds=1, out=tmp_path / "o", here=False,
                             overrides={"layers": (5, 2, 2)})
    assert plan.cfg.layers == (5, 2, 2)


def test_the_registry_chooses_planners_by_name_and_config():
    from dataclasses import asdict

    from nnsample.baselines.rrt import RRTConfig
    from nnsample.experiments.registry import Entry

    assert planners.PLANNERS == ("nn", "mppi", "rrt", "reactive") and planners.ONLINE == ("nn", "mppi")
    assert planners.entry_of(ns.PlannerConfig()).name == "nn"
    assert planners.entry_of(MPPIConfig()).name == "mppi"
    assert isinstance(planners.online(ns.PlannerConfig(n=16)), NNPlanner)
    assert isinstance(planners.online(MPPIConfig(K=32)), MPPIPlanner)
    with pytest.raises(ValueError, match="offline planner"):
        planners.online(RRTConfig())
    with pytest.raises(ValueError, match="online planner"):
        planners.online("nn")
    cfg = ns.PlannerConfig(n=64, layers=(5, 10, 2), v_bounds=(0.0, 10.0))
    assert planners.get("nn").config_from_dict(json.loads(json.dumps(asdict(cfg)))) == cfg
    missing = Entry("x", "online", "a planner whose extra is absent", config="no_such_pkg.m:C",
                    planner="no_such_pkg.m:P", extra="xextra")
    with pytest.raises(ModuleNotFoundError, match="optional extra 'xextra'"):
        missing.make()
