"""CommonRoad's reactive planner as an offline peer: it solves the ZAM tutorial scene with the
closed loop's columns and the drivability checker's approval, succeeds by the NN sampler's
definition, follows its last plan and then stops when replanning fails, reports a scene it
cannot set up, refuses bad settings and non-CommonRoad scenarios, and is built by name."""

import copy
import math

import numpy as np
import pytest

pytest.importorskip("commonroad", reason="the reactive planner needs the extra 'commonroad'")
pytest.importorskip("commonroad_dc", reason="the reactive planner needs the extra 'commonroad'")
pytest.importorskip("commonroad_rp", reason="needs commonroad-reactive-planner (extra 'commonroad')")
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

from nnsample.baselines.reactive import ReactiveConfig  # noqa: E402
from nnsample.baselines.reactive import planner as rp  # noqa: E402
from nnsample.common.paths import REPO  # noqa: E402
from nnsample.experiments import registry  # noqa: E402
from nnsample.planning.contract import OfflinePlanner  # noqa: E402
from nnsample.planning.result import final_row  # noqa: E402
from nnsample.world import scenarios  # noqa: E402
from nnsample.world.commonroad import from_commonroad  # noqa: E402
from nnsample.world.model import brake_control  # noqa: E402

ZAM = REPO / "data" / "commonroad" / "ZAM_Tutorial-1_1_T-1.xml"
STATE = ["x", "y", "phi", "v"]


@pytest.fixture(scope="module")
def scene():
    return from_commonroad(ZAM)


@pytest.fixture(scope="module")
def run(scene):
    return registry.get("reactive").make().plan(scene, 0)


def test_registry_builds_it_as_an_offline_planner():
    entry = registry.get("reactive")
    assert entry.kind == "offline" and entry.config_class() is ReactiveConfig
    planner = entry.make()
    assert isinstance(planner, rp.ReactivePlanner) and isinstance(planner, OfflinePlanner)
    assert planner.config == ReactiveConfig() and planner.name == "reactive"
    assert registry.make("reactive", ReactiveConfig(d_max=2.0)).config.d_max == 2.0
    assert "commonroad-reactive-planner" in entry.library_versions()
    with pytest.raises(ValueError, match="offline planner"):
        registry.online(ReactiveConfig())


def test_it_solves_the_tutorial_scene_with_the_closed_loops_rows(run, scene):
    assert run.success and run.reason == scene.world.success_reason
    assert run.planner == "reactive" and run.seed == 0
    assert list(run.steps.columns) == list(final_row(np.zeros(4), 0, 1, 0.0))
    z = run.steps[STATE].to_numpy()
    np.testing.assert_allclose(run.steps["t"], 0.1 * np.arange(len(z)), atol=1e-12)
    np.testing.assert_array_equal(z[0], scene.problem.start)
    # success where the NN sampler's loop has it: the first step whose state reaches the goal
    reached = [scene.world.goal_reached(z[k], 0.1 * k) for k in range(1, len(z))]
    assert reached[-1] and not any(reached[:-1])
    ok, clearance, problems = scene.world.verify(z, scene.vehicle, scene.ts)
    assert ok and problems == [] and clearance > 0.0
    body = run.steps.iloc[:-1]
    assert np.all(np.abs(body[["a0", "a1"]].to_numpy()) <= 1.0 + 1e-9)
    assert (body["work"] == 0).all() and not body["fallback"].any()


def test_it_replans_every_few_steps_and_records_its_measurements(run):
    freq = ReactiveConfig().replanning_frequency
    body = run.steps.iloc[:-1]
    planned = np.flatnonzero(np.isfinite(body["tau_a_s"].to_numpy()))
    np.testing.assert_array_equal(planned, np.arange(0, len(body), freq))
    info = run.info
    assert info["replans"] == len(planned) and info["replan_failures"] == 0
    assert info["emergency_steps"] == 0 and info["fallback_steps"] == 0
    assert 0.0 < info["plan_time_mean_s"] <= info["plan_time_max_s"]
    assert set(body["plan_status"]) <= {"reached", "free"}


def test_rows_are_at_the_centre_of_gravity(scene):
    vp = scene.vehicle
    z = np.array([3.0, -2.0, 0.7, 5.0])
    state = rp.rear_state(z, np.array([0.3, 0.1]), vp, 4)
    np.testing.assert_allclose(state.position, z[:2] - vp.lr * np.array([math.cos(0.7),
                                                                          math.sin(0.7)]))
    np.testing.assert_allclose(rp.cog(state, vp), z)
    np.testing.assert_allclose(rp.controls(state, vp), [0.3, 0.1])


def test_it_is_deterministic_and_ignores_the_seed(scene):
    short = scene.with_(time_limit_s=0.5)
    a = rp.ReactivePlanner().plan(short, 0).steps.drop(columns="tau_a_s")
    b = rp.ReactivePlanner().plan(short, 7).steps.drop(columns="tau_a_s")
    assert len(a) == 6
    assert a.equals(b)


def test_a_failed_replanning_follows_the_last_plan_then_stops(scene, monkeypatch):
    calls = []
    original = rp._Package.plan

    def first_only(self, *args, **kw):
        calls.append(1)
        return original(self, *args, **kw) if len(calls) == 1 else None

    monkeypatch.setattr(rp._Package, "plan", first_only)
    cfg = ReactiveConfig(time_steps_computation=6, standstill_lookahead=5)  # 7 states: 6 steps
    r = rp.ReactivePlanner(cfg).plan(scene.with_(time_limit_s=1.0), 0)
    s = r.steps.iloc[:-1]
    assert not r.success and r.reason == "time limit 1 s reached"
    assert s["plan_status"][:3].nunique() == 1 and s["plan_status"][0] in ("reached", "free")
    assert list(s["plan_status"][3:6]) == ["previous plan"] * 3
    assert list(s["plan_status"][6:]) == ["emergency stop"] * 4
    assert not s["fallback"][:3].any() and s["fallback"][3:].all()
    assert np.isfinite(s["tau_a_s"][3:]).all()  # it tried at every step after the failure
    assert r.info["replans"] == 1 and r.info["replan_failures"] == 7
    assert r.info["failure_reasons"] == {"no feasible trajectory": 7}
    assert r.info["fallback_steps"] == 3 and r.info["emergency_steps"] == 4
    vp = scene.vehicle
    for k in range(6, 10):  # the emergency stop brakes on the paper's model
        z = s[STATE].iloc[k].to_numpy()
        want = brake_control(z, np.array([s["a0"].iloc[k], 0.0]), vp, scene.ts)
        np.testing.assert_allclose(s[["a0", "a1"]].iloc[k], want)
    assert np.all(np.diff(r.steps["v"].to_numpy()[6:]) < 0)


def test_a_scene_it_cannot_set_up_is_a_failed_run_not_a_crash(scene):
    world = copy.copy(scene.world)
    world.problem = copy.deepcopy(scene.world.problem)
    world.problem.initial_state.position = np.array([500.0, 300.0])  # on no lanelet
    r = rp.ReactivePlanner().plan(scene.with_(world=world), 0)
    assert not r.success and r.reason.startswith("planner failed: no route")
    assert len(r.steps) == 1
    r = rp.ReactivePlanner().plan(scene.with_(ts=0.2), 0)
    assert not r.success and "dt = 0.1 s differs from T_s = 0.2 s" in r.reason


def test_a_scenario_without_a_commonroad_scene_is_refused():
    with pytest.raises(ValueError, match="CommonRoad scenes only.*'exp1'"):
        rp.ReactivePlanner().plan(scenarios.get("exp1"), 0)
    with pytest.raises(ValueError, match="CommonRoad scenes only"):
        rp.ReactivePlanner().plan("exp1", 0)


@pytest.mark.parametrize("field, value, match", [
    ("time_steps_computation", 1, "time_steps_computation must be an integer >= 2"),
    ("time_steps_computation", 2.5, "time_steps_computation must be an integer"),
    ("replanning_frequency", 0, "replanning_frequency must be an integer >= 1"),
    ("replanning_frequency", 61, "replanning_frequency must be <= time_steps_computation"),
    ("continuous_collision_check", 1, "continuous_collision_check must be a bool"),
    ("low_vel_mode_threshold", -1.0, "low_vel_mode_threshold must be a number >= 0"),
    ("constraints_to_check", ("speed",), "constraints_to_check must be distinct names"),
    ("standstill_lookahead", 61, "standstill_lookahead must be <= time_steps_computation"),
    ("safety_margin_dynamic_obstacles", math.nan, "safety_margin_dynamic_obstacles must be"),
    ("num_sampling_levels", 1, "num_sampling_levels must be an integer >= 2"),
    ("t_min", 0.0, "t_min must be a number > 0"),
    ("t_min", 7.0, "t_min must be <= the horizon"),
    ("max_deceleration_ratio", 1.5, r"max_deceleration_ratio must be in \(0, 1\]"),
    ("d_min", 4.0, "d_min must be < d_max"),
    ("vel_init_samples", 0, "vel_init_samples must be an integer >= 1"),
    ("extend_ahead_m", -5.0, "extend_ahead_m must be a number >= 0"),
    ("extend_behind_m", "10", "extend_behind_m must be a number"),
])
def test_bad_settings_are_refused(field, value, match):
    with pytest.raises(ValueError, match=f"ReactiveConfig.{match}"):
        ReactiveConfig(**{field: value})


def test_bad_config_and_seed_are_refused(scene):
    with pytest.raises(ValueError, match="config must be a ReactiveConfig"):
        rp.ReactivePlanner(dict(d_max=2.0))
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        rp.ReactivePlanner().plan(scene, -1)
