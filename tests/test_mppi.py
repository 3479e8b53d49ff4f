"""MPPI peer (issue 6): same model, bounds, rate limit, perception and loop contract."""

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("pytorch_mppi")

from nnsample import metrics, scenarios  # noqa: E402
from nnsample.baselines import mppi  # noqa: E402
from nnsample.closed_loop import simulate as nn_simulate  # noqa: E402
from nnsample.collision import chassis_radius, collides, collides_swept, extrapolate, halfplanes  # noqa: E402
from nnsample.mission import Mission, Scenario  # noqa: E402
from nnsample.model import VehicleParams, step  # noqa: E402

torch.set_num_threads(1)
VP = VehicleParams()
NN_COLUMNS = ["t", "x", "y", "phi", "v", "a0", "a1", "waypoint", "tau_a_s",
              "reached_in_prediction", "fallback", "plan_status", "plan_value", "work"]


def test_torch_dynamics_equal_model_step():
    rng = np.random.default_rng(0)
    z = rng.uniform([-50, -50, -10, -20], [50, 50, 10, 20], size=(500, 4))
    a = rng.uniform(-1, 1, size=(500, 2))
    got = mppi.dynamics_torch(torch.tensor(z), torch.tensor(a), VP, 0.1).numpy()
    np.testing.assert_allclose(got, step(z, a, VP, 0.1), rtol=1e-12, atol=1e-12)


def test_model_dynamics_rate_limit_and_collision_match_reference():
    cfg = mppi.MPPIConfig(K=64, horizon=5, dtype="float64")
    m = mppi._Model(cfg, VP)
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(-7, 7, (10, 2)), rng.uniform(-3, 3, 10),
                           rng.uniform(0, 25, 10)])  # up to 2.5 m per step: swept contacts
    m.set_step(np.array([5.0, 2.0, 0.0, 0.0]), pts)
    s = torch.zeros(64, 8, dtype=torch.float64)
    s[:, 2] = torch.tensor(rng.uniform(-3, 3, 64))
    s[:, 3] = torch.tensor(rng.uniform(-3, 3, 64))
    s[:, 4] = torch.tensor(rng.uniform(-1, 1, 64))
    u = torch.tensor(rng.uniform(-1, 1, (64, 2)))
    nxt = m.dynamics(s, u, 0)
    a0 = nxt[:, 4].numpy()
    assert np.all(np.abs(a0 - s[:, 4].numpy()) <= VP.rate_limit(0.1) + 1e-12)
    assert np.all(np.abs(a0) <= 1.0)
    a = np.column_stack([a0, u[:, 1].numpy()])
    np.testing.assert_allclose(nxt[:, :4].numpy(), step(s[:, :4].numpy(), a, VP, 0.1), atol=1e-12)
    hp = halfplanes(VP.chassis)
    p0, p1 = extrapolate(pts, 0, 0.1), extrapolate(pts, 1, 0.1)
    ref = collides_swept(s[:, :3].numpy(), nxt[:, :3].numpy(), p0[None], p1[None], hp,
                         chassis_radius(VP.chassis)).any(-1)
    np.testing.assert_array_equal(nxt[:, 6].numpy() > 0, ref)
    assert ref.any() and not ref.all()
    at_samples = collides(nxt[:, :3].numpy(), p1, hp).any(-1)
    assert np.all(ref >= at_samples) and (ref & ~at_samples).any()  # swept adds contacts


def test_sampled_controls_respect_bounds_and_rate_limit():
    sc = scenarios.get("exp5-3wp")
    cfg = mppi.MPPIConfig(K=128, horizon=30)
    m = mppi._Model(cfg, sc.vehicle)
    m.set_step(sc.mission.waypoints[0], sc.perceive(sc.mission.start, 0.0))
    ctrl = mppi._make_mppi(m, cfg, sc.vehicle)
    with torch.no_grad():
        ctrl.command(m.initial_state(np.asarray(sc.mission.start), 0.0))
    u = ctrl.perturbed_action
    assert float(u.abs().max()) <= 1.0
    a0 = ctrl.states[0, :, :, 4].numpy()
    steps = np.diff(np.concatenate([np.zeros((a0.shape[0], 1)), a0], 1), axis=1)
    assert np.abs(steps).max() <= 0.05 + 1e-6
    assert np.abs(a0).max() <= 1.0


def test_exp2_short_closed_loop_forward_without_collision():
    sc = scenarios.get("exp2-nn522").with_(time_limit_s=1.0)
    r = mppi.simulate(sc, seed=0, budget=128)
    df = r.steps
    assert list(df.columns) == NN_COLUMNS
    ref = nn_simulate(sc.with_(time_limit_s=0.1), seed=0,
                      config=__import__("nnsample").PlannerConfig(n=8, n_restarts=1,
                                                                  backend="numpy"))
    assert list(ref.steps.columns) == NN_COLUMNS
    assert len(df) == 11 and math.isclose(df["t"].iloc[-1], 1.0)
    last = df.iloc[-1]
    assert np.isnan(last["a0"]) and np.isnan(last["tau_a_s"]) and last["work"] == 0
    assert last["plan_status"] == "" and not last["fallback"]
    assert df["x"].iloc[-1] > 12.0  # 50 km/h for ~1 s
    assert np.all(np.diff(df["x"]) > 0)
    assert np.all(np.abs(np.diff(df["a0"].dropna())) <= 0.05 + 1e-12)
    assert df["a1"].dropna().abs().max() <= 1.0
    assert not df["fallback"].any()
    s = metrics.summarize(r)
    assert s["collisions"] == 0 and s["steps"] == 10
    assert isinstance(r.config, mppi.MPPIConfig) and r.config.K == 128
    assert (df["work"].iloc[:-1] >= 128 * 200).all()


def test_plant_rollout_agrees_with_batch_flags():
    sc = Scenario("wall", Mission([0, 2, 0, 0], [[5, 2, 0, 0]]),
                  obstacle_points=[[-6.0, 2.0, 0.0, 0.0], [-6.0, 2.5, 0.0, 0.0]])
    cfg = mppi.MPPIConfig(K=8, horizon=40, dtype="float64")
    m = mppi._Model(cfg, sc.vehicle)
    z = np.asarray(sc.mission.start)
    m.set_step(sc.mission.waypoints[0], sc.perceive(z, 0.0))
    U = torch.zeros(40, 2, dtype=torch.float64)
    U[:, 1] = -1.0  # full reverse into the points behind
    status, value = m.evaluate(z, 0.0, U)
    s = m.initial_state(z, 0.0)[None]
    hit = None
    for t in range(40):
        s = m.dynamics(s, U[t:t + 1], t)
        if s[0, 6] > 0 and hit is None:
            hit = t + 1
    assert status == "collided" and value == float(hit)
    U[:, 1] = 1.0  # forward: free of the points, towards the goal
    status, value = m.evaluate(z, 0.0, U)
    assert status in ("free", "reached")


@pytest.mark.parametrize("budget", ["foo", 0, -3, True, 2.5])
def test_bad_budget_raises(budget):
    with pytest.raises(ValueError, match="budget"):
        mppi.simulate(scenarios.get("exp2-nn522"), budget=budget)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="K"):
        mppi.simulate(scenarios.get("exp2-nn522"), K=0)
    with pytest.raises(ValueError, match="seed"):
        mppi.simulate(scenarios.get("exp2-nn522"), seed=-1)
    with pytest.raises(ValueError, match="lambda_"):
        mppi.MPPIConfig(lambda_=float("nan"))
    with pytest.raises(ValueError, match="unknown MPPI setting"):
        mppi.simulate(scenarios.get("exp2-nn522"), budget=8, temperature=1.0)
    with pytest.raises(ValueError, match="Mission.start"):
        Scenario("nan", Mission([np.nan, 0, 0, 0], [[1, 0, 0, 0]]))
    with pytest.raises(ValueError, match="scenario"):
        mppi.simulate("exp1")
