"""The fidelity score, the move/reversal definition, and the study's readings (Taichi = twin)."""

import json
import math

import numpy as np
import pandas as pd
import pytest

import nnsample as ns
from nnsample.common import hostmath
from nnsample.common.paths import REPO
from nnsample.nn.rollout import ANY_QUANTUM, LEN_BITS, REACHED, pack_key
from nnsample.planning import metrics
from nnsample.studies import fidelity, paper, study


def test_paper_seed0_is_a_three_point_turn():
    d = pd.read_csv(REPO / "data" / "paper" / "exp1_states_seed0.csv")
    mv = metrics.moves(d["v_kmh"].to_numpy() / 3.6)
    assert np.round(mv, 1).tolist() == [10.3, -7.9, 3.7]
    assert metrics.reversals(d["v_kmh"].to_numpy() / 3.6) == 2


def test_manoeuvre_names_and_the_seed_that_matches_the_papers():
    d = pd.read_csv(REPO / "data" / "paper" / "exp1_states_seed0.csv")
    v_paper = d["v_kmh"].to_numpy() / 3.6
    assert metrics.manoeuvre(v_paper) == "3-point turn +\u2212+"
    assert metrics.manoeuvre(np.full(30, -2.0)) == "reverse only \u2212"
    assert metrics.manoeuvre(np.zeros(5)) == "no move"
    fwd, rev = np.full(20, 2.0), np.full(20, -2.0)
    assert metrics.manoeuvre(np.r_[fwd, rev, 0.0]) == "1 reversal +\u2212"
    traj = pd.concat([pd.DataFrame(dict(seed=0, v=np.r_[rev, 0.0])),
                      pd.DataFrame(dict(seed=1, v=np.r_[rev, fwd, rev, 0.0])),
                      pd.DataFrame(dict(seed=2, v=np.r_[fwd, rev, fwd, 0.0]))])
    assert metrics.matching_seed(traj, v_paper) == 2  # the same directions in the same order
    assert metrics.matching_seed(traj[traj["seed"] < 2], v_paper) == 1  # as many reversals
    assert metrics.matching_seed(traj[traj["seed"] < 1], v_paper) == 0


def test_short_moves_are_merged_away():
    v = np.r_[np.full(20, 2.0), np.full(3, -1.0), np.full(20, 2.0), np.full(30, -1.0), 0.0]
    assert metrics.moves(v) == pytest.approx([8.0, -3.0])  # the 0.3 m reverse creep is dropped
    assert metrics.moves(np.zeros(5)) == []
    assert metrics.reversals(np.zeros(5)) == 0


def test_agreement_rule_and_floors():
    assert fidelity.agrees(36.0, 29.0, "speed")  # 25 % of 29 = 7.25 km/h
    assert not fidelity.agrees(37.0, 29.0, "speed")
    assert fidelity.agrees(-5.0, -1.1, "speed")  # the 5 km/h floor
    assert fidelity.agrees(0.63, 0.51, "y") and not fidelity.agrees(0.64, 0.51, "y")
    assert not fidelity.agrees(math.nan, 1.0, "time")


def test_paper_shares_match_the_declared_numbers():
    for name in ("exp5-3wp", "exp5-2wp"):
        sh = fidelity.paper_shares(name)
        printed = {q: v for q, _k, v in paper.PRINTED[name]}
        assert sh["a1_saturated_share"] == pytest.approx(printed["a1_saturated_share"], abs=1e-3)
        assert sh["a0_saturated_share"] == pytest.approx(printed["a0_saturated_share"], abs=1e-3)
        assert (sh["a0_saturated_share"], sh["a0_rate_share"]) == pytest.approx(
            fidelity.PAPER_STEERING[name], abs=1e-3)


def _fake_run(seeds, v_profile, y_max=0.2):
    rows, traj = [], []
    for s in range(seeds):
        v = np.asarray(v_profile, float)
        t = np.arange(len(v)) * 0.1
        x = np.r_[0.0, np.cumsum(v[:-1] * 0.1)]
        traj.append(pd.DataFrame(dict(seed=s, t=t, x=x, y=y_max * np.sin(t), phi=0.0, v=v,
                                      a0=np.r_[np.full(len(v) - 1, 1.0), np.nan],
                                      a1=np.r_[np.full(len(v) - 1, -1.0), np.nan], waypoint=0)))
        rows.append(dict(seed=s, success=True, collisions=0, tau_a_mean_s=0.05,
                         path_len_m=float(np.sum(np.abs(v[:-1])) * 0.1), y_abs_max_m=y_max,
                         three_point_turn=False, smoothness_per_m=0.1, sim_time_s=t[-1]))
    return pd.DataFrame(rows), pd.concat(traj, ignore_index=True)


def test_score_counts_what_it_says():
    s, t = _fake_run(3, np.r_[np.full(40, 50 / 3.6), 0.0])  # 50 km/h, then the final record
    st = fidelity.stats(s, t)
    assert st["v_max_kmh"] == pytest.approx(50.0) and st["three_point_turns"] == 0
    assert st["a0_saturated_share"] == 1.0 and st["a1_saturated_share"] == 1.0
    num = fidelity.numbers({"exp2-nn522": st})
    assert len(num) == 4
    # v min 0 (the final record) fails, mean ~48.8 and max 50 agree, |y|max 0.2 vs 0.51 fails
    assert num.set_index("quantity")["holds"].to_dict() == {
        "y_abs_max_m": False, "v_min_kmh": False, "v_mean_kmh": True, "v_max_kmh": True}
    cl = fidelity.claims({"exp2-nn522": st})
    assert cl["holds"].all() and set(cl["set"]) == {"calibration"}
    sc = fidelity.score(num, cl).set_index("set")
    assert sc.loc["calibration", "numbers_agree"] == 2 and sc.loc["test", "numbers"] == 0
    assert sc.loc["target", "numbers"] == sc.loc["all", "numbers"] == 4  # no shares in exp2
    # Experiment 5 adds its seed-0 time and two control shares; the target leaves the shares out
    num5 = fidelity.numbers({"exp2-nn522": st, "exp5-3wp": st})
    sc5 = fidelity.score(num5, cl).set_index("set")
    assert (sc5.loc["all", "numbers"], sc5.loc["target", "numbers"]) == (4 + 9, 4 + 7)
    assert sc5.loc["all", "numbers_agree"] - sc5.loc["target", "numbers_agree"] == int(
        num5[num5["kind"] == "share"]["holds"].sum())


def test_timing_claims_are_the_tau_claims_and_counted_apart():
    s, t = _fake_run(3, np.r_[np.full(40, 50 / 3.6), 0.0])
    st = {n: dict(fidelity.stats(s, t)) for n in fidelity.CALIBRATION + fidelity.TEST}
    for n, tau in zip(("exp2-nn522", "exp2-nn5102", "exp2-nn510102"), (0.1, 0.3, 0.5), strict=True):
        st[n]["tau_a_mean_s"] = tau
    st["exp3-explicit"]["tau_a_mean_s"] = st["exp3-auxiliary"]["tau_a_mean_s"] = 0.2
    cl = fidelity.claims(st)
    assert set(cl.loc[cl["timing"], "claim"]) == {"larger NN, larger tau_a",
                                                 "obstacle points raise tau_a"}
    sc = fidelity.score(fidelity.numbers(st), cl).set_index("set")
    assert sc.loc["test", "timing_claims_hold"] == 1 and sc.loc["all", "timing_claims_hold"] == 2
    # a slower recording of experiment 2 flips the obstacle claim and no other
    st["exp2-nn522"]["tau_a_mean_s"] = 0.25
    sc2 = fidelity.score(fidelity.numbers(st), fidelity.claims(st)).set_index("set")
    assert sc2.loc["test", "timing_claims_hold"] == 0
    untimed = sc["claims_hold"] - sc["timing_claims_hold"]
    pd.testing.assert_series_equal(sc2["claims_hold"] - sc2["timing_claims_hold"], untimed)


def test_every_printed_number_is_counted_once():
    names = [n for n in paper.PRINTED]
    assert set(names) == set(fidelity.CALIBRATION) | set(fidelity.TEST)
    assert sum(len(v) for v in paper.PRINTED.values()) == 53


def test_reach_quantum_ranks():
    st = np.array([REACHED] * 3)
    steps = np.array([17, 12, 25])
    idx = np.arange(3)
    assert np.argmin(pack_key(st, steps, idx, 1)) == 1  # earliest
    assert np.argmin(pack_key(st, steps, idx, ANY_QUANTUM)) == 0  # any: the lowest index
    assert np.argmin(pack_key(st, steps, idx, 10)) == 0  # 17 and 12 share bin 1
    cfg = ns.PlannerConfig(reach_rank="binned", reach_bin=10, reach_tie="index")
    assert cfg.batch_bound(REACHED, 1) == 9  # a winner must reach before step 10
    assert cfg.with_(incumbent="ties_to_new").batch_bound(REACHED, 1) == 19
    assert ns.PlannerConfig(reach_rank="any", reach_tie="index").batch_bound(REACHED, 0) == 0
    # the default ranks ties by length: a candidate may reach to the end of the incumbent's bin
    assert ns.PlannerConfig().batch_bound(REACHED, 1 << LEN_BITS) == 39


def test_sigma_scales_leave_nn522_alone():
    """Every sigma scaling leaves NN-[5,2,2]'s range as drawn (so its runs repeat bit for bit)
    and shrinks the larger networks' as documented."""
    base = ns.PlannerConfig(sigma_scale="none")
    for scale in ("inv_sqrt_params", "inv_params"):
        assert base.with_(sigma_scale=scale).sigma_bounds == base.sigma_bounds
    big = base.with_(layers=(5, 10, 2))  # 82 parameters
    lo, hi = big.with_(sigma_scale="inv_params").sigma_bounds
    assert hi == pytest.approx(base.sigma_max * 18 / 82) and lo == pytest.approx(base.sigma_min * 18 / 82)
    assert big.with_(sigma_scale="inv_sqrt_params").sigma_bounds[1] == pytest.approx(
        base.sigma_max * (18 / 82) ** 0.5)


@pytest.mark.parametrize("kw", [dict(incumbent="ties_to_new"), dict(incumbent="replace"),
                                dict(reach_rank="any", incumbent="ties_to_new"),
                                dict(reach_rank="binned", reach_bin=7),
                                dict(reach_rank="binned", reach_bin=5, incumbent="ties_to_new"),
                                dict(v_virtual=1.0), dict(feature_frame="start"), dict(output="clip"),
                                dict(sigma_scale="inv_sqrt_params",
                                                          sigma_max=10.0)])
def test_readings_taichi_equals_numpy(ti_cpu, kw):
    sc = ns.scenarios.get("exp5-3wp")
    z = np.asarray(sc.mission.start, float)
    pts = sc.perceive(z, 0.0)
    cfg = ns.PlannerConfig(n=160, n_restarts=3, **kw)
    for goal in (sc.mission.waypoints[0], np.array([1.0, 2.0, 0.0, 0.0])):
        args = (z, 0.0, goal, pts, np.zeros(cfg.n_params), 3, 0)
        a = ns.TSHC(cfg).plan(*args)
        b = ns.TSHC(cfg.with_(backend="numpy")).plan(*args)
        assert a.status == b.status and a.value == pytest.approx(b.value, rel=1e-5)
        assert [k >> 60 for k in a.keys] == [k >> 60 for k in b.keys]
        assert np.allclose(a.theta, b.theta, atol=1e-5)


def test_virtual_velocity_constraint_is_respected(ti_cpu):
    """Every step the planner predicts to reach obeys |v_goal - v| <= eps_v + kappa d."""
    from nnsample.nn.tshc import rollout_taichi

    sc = ns.scenarios.get("exp1")
    cfg = ns.PlannerConfig(n=512, n_restarts=2, v_virtual=0.5)
    z, goal = np.zeros(4), sc.mission.waypoints[0]
    theta = np.random.default_rng(1).normal(0, 2, size=(512, cfg.n_params)).astype(np.float32)
    r = rollout_taichi(theta, z, 0.0, goal, np.zeros((0, 4)), cfg, record=True)
    ok = r.status != 2  # not discarded
    assert ok.any() and (~ok).any()
    tr = r.traj[ok]
    d = np.hypot(goal[0] - tr[..., 0], goal[1] - tr[..., 1])
    lim = cfg.tolerances.v + cfg.v_virtual * d
    good = np.isfinite(tr[..., 3])
    assert (np.abs(goal[3] - tr[..., 3])[good] <= lim[good] + 1e-4).all()


def test_theta_init_random_is_keyed_by_the_seed():
    cfg = ns.PlannerConfig(theta_init="random", theta_init_sigma=3.0)
    a, b, c = cfg.initial_theta(0), cfg.initial_theta(0), cfg.initial_theta(1)
    assert a.dtype == np.float32 and np.array_equal(a, b) and not np.array_equal(a, c)
    assert 1.0 < float(np.std(a)) < 6.0
    assert not ns.PlannerConfig().initial_theta(0).any()


@pytest.mark.parametrize("field,value", [("incumbent", "keep"), ("sigma_scale", "sqrt"),
                                         ("theta_init", "wide"), ("reach_rank", "latest"),
                                         ("reach_bin", 0), ("v_virtual", -1.0),
                                         ("v_virtual", float("nan")), ("feature_frame", "world"),
                                         ("output", "relu")])
def test_bad_reading_is_a_clear_error(field, value):
    with pytest.raises(ValueError, match=field):
        ns.PlannerConfig(**{field: value})


def test_host_math_is_libm_on_small_arrays():
    x = np.linspace(-4, 4, 101)
    assert [float(v) for v in hostmath.cos(x)] == [math.cos(v) for v in x]
    assert hostmath.tanh(0.3) == math.tanh(0.3) and np.ndim(hostmath.tanh(0.3)) == 0
    big = np.linspace(-4, 4, 1000)
    assert np.allclose(hostmath.sin(big), np.sin(big), rtol=0, atol=1e-15)


def test_study_quick_runs_and_scores(tmp_path, ti_cpu):
    out = tmp_path / "study"
    write = tmp_path / "fidelity_study.csv"
    assert study.main(["before", "binned20"], seeds=1, out=out, write=write, quick=True,
                      scenarios=["exp2-nn522-25m"]) == 0
    df = pd.read_csv(write)
    assert list(df["experiment"]) == ["exp2-nn522-25m", "(claims)"] * 2
    assert json.loads(df["overrides"].iloc[2]) == {"reach_bin": 20, "reach_rank": "binned"}
    assert (df["numbers"].dropna() == 4).all()
    cfgs = [json.loads((out / r / "exp2-nn522-25m" / "run.json").read_text())["settings"]["config"]
            for r in ("before", "binned20")]
    assert cfgs[0]["reach_rank"] == "earliest" and cfgs[1]["reach_rank"] == "binned"
    with pytest.raises(ValueError, match="unknown reading"):
        study.parse_reading("no-such-reading")


def test_more_seeds_extend_a_run(tmp_path, ti_cpu):
    from nnsample.experiments import runner

    cfg = ns.PlannerConfig(n=64, n_restarts=2)
    d = runner.run_experiment("exp2-nn522-25m", seeds=1, out=tmp_path, config=cfg, progress=False)
    first = (d / "seeds" / "seed_0.csv").read_text()
    runner.run_experiment("exp2-nn522-25m", seeds=2, out=tmp_path, config=cfg, progress=False)
    assert (d / "seeds" / "seed_0.csv").read_text() == first  # kept, not rerun
    assert len(pd.read_csv(d / "summary.csv")) == 2
    with pytest.raises(ValueError, match="other settings"):
        runner.run_experiment("exp2-nn522-25m", seeds=2, out=tmp_path, progress=False,
                              config=cfg.with_(v_virtual=0.5))


def test_wilson_and_bootstrap_intervals():
    lo, hi = metrics.wilson_interval(9, 10)
    assert (round(lo, 3), round(hi, 3)) == (0.596, 0.982)
    assert metrics.wilson_interval(0, 10)[0] == 0.0
    assert metrics.wilson_interval(10, 10)[1] == pytest.approx(1.0)
    v = np.arange(100.0)
    lo, hi = metrics.bootstrap_interval(v, n_boot=2000)
    assert lo < 49.5 < hi and hi - lo < 15
    assert metrics.bootstrap_interval(v, n_boot=500) == metrics.bootstrap_interval(v, n_boot=500)


def test_defaults_table_holds_todays_score_on_the_committed_runs():
    table = pd.read_csv(fidelity.DEFAULTS_TABLE)
    assert set(table["set"]) == {"calibration", "test", "all", "target"}
    today = table[table["default"].str.startswith("today")].set_index("set")
    score, commits = fidelity.score_runs(REPO / "data")
    for r in score.itertuples():
        assert (today.loc[r.set, "numbers_agree"], today.loc[r.set, "numbers"],
                today.loc[r.set, "claims_hold"], today.loc[r.set, "claims"],
                today.loc[r.set, "timing_claims_hold"]) == (
            r.numbers_agree, r.numbers, r.claims_hold, r.claims, r.timing_claims_hold)
    assert set(today["runs_at"].iloc[0].split()) == set(commits)
