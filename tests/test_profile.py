"""The per-step profile (nnsample.experiments.profile) and the roofline's counts: what they
count must agree with what the planner did.  No timing is asserted."""

import numpy as np
import pytest

import nnsample as ns
from nnsample.experiments import profile as prof
from nnsample.experiments import roofline
from nnsample.world import scenarios


def test_occupancy_counts_groups_to_their_longest_lane():
    live, ran = prof.occupancy(np.array([3, 1, 0, 2, 5]), 2)
    # groups (3, 1), (0, 2), (5, pad 0): each runs L = 2 lanes for its longest lane
    assert live == 11
    assert ran == 2 * (3 + 2 + 5)


def test_ends_partition_the_candidates():
    from nnsample.nn.rollout import COLLIDED, FREE, PRUNED, REACHED

    status = np.array([REACHED, COLLIDED, PRUNED, PRUNED, FREE])
    steps = np.array([4, 2, 3, 9, 9])
    e = prof._ends(status, steps, bound=9, horizon=9)
    assert [e[f"n_{k}"] for k in prof.ENDS] == [1, 1, 1, 1, 1]
    assert e["step_tent"] == 3 and e["step_bound"] == 9


@pytest.fixture(scope="module")
def short_profile():
    ns.init(arch="cpu")
    sc = scenarios.get("exp5-3wp").with_(time_limit_s=0.3)
    cfg = scenarios.nn_config("exp5-3wp", ns.PlannerConfig(n=512, horizon=60, n_restarts=3))
    return sc, cfg, *prof.profile(sc, cfg, seed=0)


def test_profile_sees_every_launch_and_the_planners_work(short_profile):
    from nnsample.experiments.closed_loop import simulate
    from nnsample.nn.planner import NNPlanner

    sc, cfg, steps, launches = short_profile
    ref = simulate(sc, NNPlanner(cfg), seed=0).steps.iloc[:-1]
    assert len(steps) == len(ref) == 3
    # the instrumented loop is the same loop: the same work, step by step
    assert steps.work.tolist() == ref.work.tolist()
    # every candidate of every launch ends one way
    ends = launches[[f"n_{k}" for k in prof.ENDS]].sum(axis=1)
    assert (ends == launches["count"]).all()
    assert ((steps.lane_occupancy > 0) & (steps.lane_occupancy <= 1)).all()
    assert ((steps.occupancy_by_sigma > 0) & (steps.occupancy_by_sigma <= 1)).all()
    assert (launches.live_lane_steps == launches.work).all()
    assert (steps.points > 0).all()  # experiment 5 sees its lot from the start


def test_summary_shares_add_up(short_profile):
    *_, steps, _ = short_profile
    s = prof.summary(steps)
    assert s["kernel_share"] + s["host_share"] == pytest.approx(1.0)
    assert s["generate_share"] + s["rollout_share"] == pytest.approx(s["kernel_share"])
    assert sum(s[f"share_{k}"] for k in prof.ENDS) == pytest.approx(1.0)


def test_roofline_counts_grow_with_the_network_and_the_points():
    small = roofline.ops_per_step((5, 2, 2))
    mid = roofline.ops_per_step((5, 10, 2))
    big = roofline.ops_per_step((5, 10, 10, 2))
    assert small["flops"] < mid["flops"] < big["flops"]
    # the MLP's 2 i o per layer: NN-[5,10,10,2] adds a 10 x 10 layer and 10 tanh units to [5,10,2]
    assert big["flops"] - mid["flops"] == 2 * 10 * 10 + 10 * roofline.TANH_OPS
    assert small["bytes"] == 0 and mid["bytes"] == 4 * 82  # hoisted weights vs loaded ones
    assert roofline.ops_per_step((5, 2, 2), points=10)["flops"] > small["flops"]
    peak = roofline.Peak(cores=2, clock_ghz=2.5, vector_lanes=16, fma_units=2)
    assert peak.gflops == 2 * 2.5 * 16 * 2 * 2
    assert roofline.share_of_peak(peak.gflops * 1e9 / small["flops"], (5, 2, 2), peak) == \
        pytest.approx(1.0)
