"""Many-seed statistics: per-seed rows reduce to the score's own numbers, the 10-seed bootstrap
is reproducible and holds what it must, and incomplete run folders are refused."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from nnsample import plotting
from nnsample.common.paths import REPO
from nnsample.experiments import store
from nnsample.studies import fidelity
from nnsample.studies import statistics as seedstats

EXP1 = REPO / "data" / "exp1"


@pytest.fixture(scope="module")
def exp1():
    summary, traj, _meta = store.load_run(EXP1)
    return summary, traj


def test_per_seed_rows_reduce_to_the_score(exp1):
    summary, traj = exp1
    ps = seedstats.per_seed(summary, traj)
    st = fidelity.stats(summary, traj)
    assert list(ps["seed"]) == sorted(summary["seed"]) and (ps["records"] > 0).all()
    every = np.arange(len(ps))
    for q, spec in seedstats.QUANTITIES.items():
        if spec.paper_seeds > 1 and q != "solved":
            assert float(seedstats.reduce(ps, q, every)) == pytest.approx(st[q], rel=1e-12), q
    clean = (summary["success"].astype(bool) & (summary["collisions"] == 0)).sum()
    assert float(seedstats.reduce(ps, "solved", every)) == clean


def test_reducers_on_a_small_table():
    ps = pd.DataFrame(dict(v_mean_kmh=[0.0, 4.0], records=[1, 3], path_len_m=[10.0, 20.0],
                           three_point_turns=[1, 0], time_s=[5.0, 7.0]))
    idx = np.array([[0, 1], [1, 1]])
    assert seedstats.reduce(ps, "v_mean_kmh", idx).tolist() == [3.0, 4.0]  # weighted by records
    assert seedstats.reduce(ps, "P_min_m", idx).tolist() == [10.0, 20.0]
    assert seedstats.reduce(ps, "P_max_m", idx).tolist() == [20.0, 20.0]
    assert seedstats.reduce(ps, "P_mean_m", idx).tolist() == [15.0, 20.0]
    assert seedstats.reduce(ps, "three_point_turns", idx).tolist() == [1.0, 0.0]
    assert seedstats.reduce(ps, "seed0_time_s", idx).tolist() == [5.0, 7.0]


def test_interval_tail_and_draws():
    v = np.r_[np.arange(100.0), np.nan]
    lo, hi = seedstats.interval(v)
    assert lo == pytest.approx(2.475) and hi == pytest.approx(96.525)
    assert seedstats.tail(v, -1.0) == 0.0 and seedstats.tail(v, 49.5) == 0.5
    a = seedstats.draws(7, 10, 50, np.random.default_rng([0, 1]))
    b = seedstats.draws(7, 10, 50, np.random.default_rng([0, 1]))
    assert a.shape == (50, 10) and (a == b).all() and a.min() >= 0 and a.max() <= 6
    with pytest.raises(ValueError, match="n_boot = 0"):
        seedstats.draws(7, 10, 0, np.random.default_rng(0))


def test_scenario_table_is_reproducible_and_consistent(exp1):
    summary, traj = exp1
    t1, ps, boots = seedstats.scenario_table("exp1", summary, traj, n_boot=400)
    t2, _ps, _b = seedstats.scenario_table("exp1", summary, traj, n_boot=400)
    pd.testing.assert_frame_equal(t1, t2)
    assert list(t1["quantity"]) == list(seedstats.paper_values("exp1"))
    t = t1.set_index("quantity")
    for q in ("v_min_kmh", "v_mean_kmh", "v_max_kmh", "P_min_m", "P_mean_m", "P_max_m"):
        assert t.loc[q, "boot_lo"] <= t.loc[q, "ours"] <= t.loc[q, "boot_hi"], q
        assert len(boots[q]) == 400
        inside = t.loc[q, "boot_lo"] <= t.loc[q, "paper"] <= t.loc[q, "boot_hi"]
        assert t.loc[q, "inside"] == ("yes" if inside else "no")
    assert t.loc["P_min_m", "boot_lo"] == ps["path_len_m"].min()  # a min of 10 reaches the min
    assert t.loc["P_mean_m", "mean_lo"] <= t.loc["P_mean_m", "ours"] <= t.loc["P_mean_m", "mean_hi"]
    assert t.loc["tau_a_mean_s", "inside"] == "not comparable"
    r = t.loc["three_point_turns"]
    assert 0 <= r.wilson_lo <= r.rate <= r.wilson_hi <= 1 and r.paper_rate == 0.9
    assert t.loc["seed0_time_s", "n_boot"] == 0  # one seed: the per-seed percentiles, no draws
    assert (t1["n_seeds"] == len(summary)).all()


def test_paper_values_cover_every_scenario():
    for name in seedstats.SCENARIOS:
        pv = seedstats.paper_values(name)
        assert pv["solved"] == 10.0 and "v_min_kmh" in pv
    assert seedstats.paper_values("exp1")["three_point_turns"] == 9.0
    assert seedstats.paper_values("exp5-3wp")["a1_saturated_share"] == 0.513


def test_load_refuses_an_incomplete_run(tmp_path, exp1):
    summary, traj = exp1
    assert seedstats.load(tmp_path / "absent") is None
    meta = json.loads((EXP1 / "run.json").read_text())
    summary.iloc[:4].to_csv(tmp_path / "summary.csv", index=False)
    traj.to_csv(tmp_path / "trajectories.csv", index=False)
    (tmp_path / "run.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="run.json asks for seeds 0..9"):
        seedstats.load(tmp_path)


def test_same_first_seeds(exp1):
    _s, traj = exp1
    assert seedstats.same_first_seeds(traj, traj)
    moved = traj.copy()
    moved.loc[moved.index[5], "x"] += 1e-9
    assert not seedstats.same_first_seeds(moved, traj)
    assert not seedstats.same_first_seeds(traj[traj["seed"] < 3], traj)


def test_which_default_names_the_committed_runs_default():
    for name in ("exp1", "exp2-nn522"):
        today = json.loads((REPO / "data" / name / "run.json").read_text())
        stage3 = json.loads((REPO / "data" / "default-stage3" / name / "run.json").read_text())
        assert seedstats.which_default(today, name) == "today's default (stage 8b)"
        assert seedstats.which_default(stage3, name) == "stage-3 default"
        stage6 = json.loads(json.dumps(today))
        stage6["settings"]["config"]["v_virtual"] = 1.0
        del stage6["settings"]["config"]["safety_margin_m"]  # a run.json that predates the field
        assert seedstats.which_default(stage6, name) == "stage-6 default"
        other = json.loads(json.dumps(today))
        other["settings"]["config"]["n"] = 7
        assert seedstats.which_default(other, name) == "another configuration"
    meta = json.loads((REPO / "data" / "seeds100" / "stage3" / "exp1" / "run.json").read_text())
    assert seedstats.provenance(meta, "exp1", "data/seeds100/stage3") == (
        f"stage-3 default (data/seeds100/stage3/exp1, commit {meta['git_commit']})")


def test_statistics_figures_are_byte_stable(tmp_path, exp1):
    summary, traj = exp1
    t, ps, _b = seedstats.scenario_table("exp1", summary, traj, n_boot=100)
    rows = t[t["rate"].isna()]
    cols = {q: seedstats.QUANTITIES[q].column for q in rows["quantity"]}
    out = []
    for k in range(2):
        fig = plotting.seed_statistics_figure(rows, ps, cols, title="exp1")
        p = plotting.savefig(fig, "s", tmp_path / str(k))
        fig = plotting.rates_figure(t[t["rate"].notna()], title="stage-3 default")
        out.append([x.read_bytes() for x in p + plotting.savefig(fig, "r", tmp_path / str(k))])
    assert out[0] == out[1]


def test_load_hundred_prefers_todays_run_and_falls_back_to_stage3(tmp_path):
    seeds100 = REPO / "data" / "seeds100"
    assert seedstats.load_hundred("exp1", tmp_path) == (None, tmp_path / "stage3")
    (tmp_path / "stage3").mkdir()
    (tmp_path / "stage3" / "exp1").symlink_to(seeds100 / "stage3" / "exp1")
    r, folder = seedstats.load_hundred("exp1", tmp_path)
    assert folder == tmp_path / "stage3" and r[2]["git_commit"] == "e4b3eb8"
    (tmp_path / "exp1").symlink_to(seeds100 / "exp1")
    r, folder = seedstats.load_hundred("exp1", tmp_path)
    assert folder == tmp_path and seedstats.which_default(r[2], "exp1").startswith("today")
