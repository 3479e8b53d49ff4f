"""The CommonRoad benchmark: its manifest (every scene's file, source and licence), bad input named,
and a quick benchmark of one scene with the NN sampler and the reactive planner, scored by
CommonRoad's checks (solved = goal, collision-free and on the road, feasible; one outcome each)."""

import csv

import pandas as pd
import pytest

pytest.importorskip("commonroad")
pytest.importorskip("commonroad_dc")
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

from commonroad.common.solution import CommonRoadSolutionReader  # noqa: E402

from nnsample.cli import main as cli_main  # noqa: E402
from nnsample.common.paths import REPO  # noqa: E402
from nnsample.experiments import commonroad_benchmark as bench  # noqa: E402
from nnsample.studies import commonroad_benchmark as scores  # noqa: E402


def test_manifest_names_every_scene_with_its_source_and_licence():
    scenes = bench.load_manifest()
    assert len(scenes) >= 30
    assert len({s.name for s in scenes}) == len(scenes)
    rows = list(csv.DictReader(bench.MANIFEST.open()))
    assert len(rows) == len(scenes)
    for row, s in zip(rows, scenes, strict=True):
        assert row["source_repository"].startswith("CommonRoad/") and row["source_path"].endswith(".xml")
        assert len(row["source_commit"]) == 40
        assert "BSD 3-Clause" in s.licence.read_text() or "Redistribution and use" in s.licence.read_text()
        head = s.file.read_bytes()[:300]
        assert b"<commonRoad" in head and b"git-lfs" not in head  # a scenario, not an LFS pointer
    assert set(bench.QUICK_SCENES) <= {s.name for s in scenes}


def test_a_scene_the_loader_refuses_is_a_row_that_says_why(tmp_path):
    scenes = bench.select(bench.load_manifest(), ["DEU_A9-3_1_T-1"])
    plans, failed = bench.prepare(scenes, bench.variants(["reactive"]), 1, True, tmp_path)
    assert plans == [] and len(failed) == 1
    assert "uncertain position (a Rectangle)" in failed[0]["reason"]
    res = scores.score(tmp_path, scenes, bench.variants(["reactive"]), failed)
    assert len(res) == 1 and scores.outcome(res.iloc[0]) == "not set up" and not res.iloc[0]["solved"]


def test_a_crashed_seed_is_a_row_of_its_own(tmp_path):
    scenes = bench.select(bench.load_manifest(), ["ZAM_Tutorial-1_1_T-1"])
    d = tmp_path / "reactive" / scenes[0].name
    d.mkdir(parents=True)
    (d / "crashed.json").write_text('{"0": "planner crashed (killed by signal 11)"}')
    assert bench.crashes(d) == {0: "planner crashed (killed by signal 11)"}
    res = scores.score(tmp_path, scenes, bench.variants(["reactive"]))
    assert len(res) == 1 and scores.outcome(res.iloc[0]) == "crashed"
    assert scores.stored(res).empty and scores.solved_table(res).loc[0, "solved"] == 0


def test_bad_manifest_and_names_are_refused(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        bench.load_manifest(tmp_path / "none.csv")
    bad = tmp_path / "m.csv"
    bad.write_text("file,planning_problem,source_repository,source_path,source_commit,licence\n"
                   "x.xml,,CommonRoad/a,x.xml,0,lic.txt\n")
    with pytest.raises(ValueError, match="line 2: file 'x.xml' does not exist"):
        bench.load_manifest(bad)
    (tmp_path / "x.xml").write_text("<?xml version='1.0'?>")
    (tmp_path / "lic.txt").write_text("BSD 3-Clause")
    bad.write_text(bad.read_text().replace("x.xml,,", "x.xml,one,"))
    with pytest.raises(ValueError, match="planning_problem must be an integer, got 'one'"):
        bench.load_manifest(bad)
    with pytest.raises(ValueError, match="unknown scene 'nope'"):
        bench.select(bench.load_manifest(), ["nope"])
    with pytest.raises(ValueError, match="unknown variant 'rrt'"):
        bench.variants(["rrt"])
    assert cli_main(["benchmark", "commonroad", "--scenes", "nope"]) == 2


@pytest.fixture(scope="module")
def quick_results(ti_cpu, tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    scene = ["ZAM_Tutorial-1_1_T-1"]
    assert cli_main(["benchmark", "commonroad", "--quick", "--scenes", scene[0], "--planners",
                     "nn,reactive", "--out", str(out)]) == 0
    return out, pd.read_csv(out / "results.csv", keep_default_na=False, na_values=[""])


def test_quick_benchmark_scores_every_run(quick_results):
    out, res = quick_results
    assert list(res.columns) == scores.COLUMNS
    assert sorted(res["variant"]) == ["nn", "reactive"]
    for r in res.itertuples():
        assert r.solved == (r.goal_reached and r.collision_free and r.on_road and r.feasible)
        failed = set(str(r.failed_checks).split(";")) if isinstance(r.failed_checks, str) else set()
        assert bool(r.feasible) == (not failed & set(scores.TRAJECTORY_CHECKS))
        assert r.min_clearance_m >= 0.0 and r.steps > 0 and r.points_per_step_mean > 0
        path = r.solution_file if r.solution_file.startswith("/") else str(REPO / r.solution_file)
        sol = CommonRoadSolutionReader.open(path)  # the solution file reads back
        assert len(sol.planning_problem_solutions) == 1
        assert r.cost_SM1 > 0.0
    # the stored runs are the store's, resumable: a second call runs nothing new
    before = {p: p.stat().st_mtime_ns for p in out.glob("*/*/seeds/seed_0.json")}
    assert len(before) == 2
    assert cli_main(["benchmark", "commonroad", "--quick", "--scenes", "ZAM_Tutorial-1_1_T-1",
                     "--planners", "nn,reactive", "--out", str(out)]) == 0
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/*/seeds/seed_0.json")} == before


def test_outcome_classes_partition_the_runs(quick_results):
    _out, res = quick_results
    t = scores.outcomes(res)
    assert (t.sum(axis=1) == res.groupby("variant").size().reindex(t.index)).all()
    solved = scores.solved_table(res)
    assert (solved.set_index("variant")["solved"] == t["solved"]).all()
    row = res.iloc[0].to_dict()
    for field, cls in (("collision_free", "collision"), ("on_road", "off the road"),
                       ("goal_reached", "goal not reached"), ("feasible", "infeasible")):
        bad = {**row, "collision_free": True, "on_road": True, "goal_reached": True, "feasible": True,
               field: False}
        assert scores.outcome(bad) == cls
    assert scores.outcome({**row, "seed": -1}) == "not set up"


def test_a_partial_rerun_adds_to_the_table(quick_results):
    out, _res = quick_results
    assert cli_main(["benchmark", "commonroad", "--quick", "--scenes", "ZAM_Tutorial-1_1_T-1",
                     "--planners", "reactive", "--out", str(out)]) == 0
    res = pd.read_csv(out / "results.csv", keep_default_na=False, na_values=[""])
    assert sorted(res["variant"]) == ["nn", "reactive"]  # the nn run is still scored


def test_paired_compares_on_the_scenes_both_ran():
    def row(variant, scene, solved, clearance, seed=0, steps=10.0):
        return dict(variant=variant, scene=scene, seed=seed, solved=solved, steps=steps,
                    min_clearance_m=clearance)
    res = pd.DataFrame([row("nn", "A", True, 0.1), row("nn", "B", False, 0.0), row("nn", "C", True, 0.2),
                        row("m", "A", True, 0.5), row("m", "B", True, 0.4),
                        row("m", "D", True, 0.9),  # only m ran D
                        row("m", "C", False, None, seed=-1, steps=None)])  # C not set up for m
    t = scores.paired(res, "nn", "m").iloc[0]
    assert t["scenes"] == 2 and t["solved_a"] == 1 and t["solved_b"] == 2
    assert (t["both"], t["only_a"], t["only_b"], t["neither"]) == (1, 0, 1, 0)
    assert t["clearance_median_a_m"] == pytest.approx(0.05) and t["clearance_median_b_m"] == pytest.approx(0.45)
