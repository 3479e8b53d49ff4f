"""Independent verification: committed results and quick runs pass the shapely verifier, replays
are bit-identical, an interrupted run resumes without losing or half-reading a seed."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

import nnsample as ns
from nnsample.common.paths import REPO
from nnsample.experiments import replay, runner
from nnsample.world import verify

PY = sys.executable
ENV = dict(os.environ, TI_SKIP_VERSION_CHECK="ON")
COMMITTED = sorted(p for p in (REPO / "data").glob("exp*") if (p / "run.json").exists())


@pytest.fixture(scope="module")
def quick_dir(tmp_path_factory, ti_cpu):
    out = tmp_path_factory.mktemp("runs")
    return runner.run_experiment("exp5-3wp", seeds=2, quick=True, out=out, progress=False)


RECORD = REPO / "data" / "verification.csv"


@pytest.mark.parametrize("d", COMMITTED, ids=[p.name for p in COMMITTED])
def test_committed_results_verify(d):
    """Every committed run is re-verified with shapely and passes: success re-derived from the
    states equals the claim, limits and the plant equation hold, and no obstacle point or road
    bound touches the chassis, at the records or between them (the planner's swept check; with
    eq. (3) at the samples only, 6 of 100 runs had contacts between two 0.1 s samples).  The
    verdicts and minimum clearances equal the committed record ``data/verification.csv``."""
    verdicts = verify.verify_dir(d)
    assert verdicts, f"no seeds under {d}"
    record = pd.read_csv(RECORD).set_index(["scenario", "seed"])
    for v in verdicts:
        print(v.line())
        assert v.ok, v.line()
        rec = record.loc[(v.name, v.seed)]
        assert bool(rec["ok"]) == v.ok and bool(rec["success"]) == v.success, v.line()
        assert abs(float(rec["min_clearance_m"]) - v.min_clearance_m) < 1e-6 or (
            np.isinf(v.min_clearance_m) and np.isinf(float(rec["min_clearance_m"])))


def test_quick_run_verifies(quick_dir):
    for v in verify.verify_dir(quick_dir):
        assert v.ok, v.line()
        assert v.min_clearance_m > 0


def test_verifier_catches_a_collision_and_a_false_claim():
    sc = ns.scenarios.get("exp5-3wp")
    # drive straight through the lot's left row of points (y = -2) at 2 m/s
    t = np.arange(0, 4.01, 0.1)
    df = pd.DataFrame(dict(t=t, x=-4.5 + 0 * t, y=2 - 2 * t, phi=-np.pi / 2 + 0 * t,
                           v=np.full_like(t, 2.0), a0=0.0, a1=ns.VehicleParams().a_idle))
    success, clear, problems = verify.verify_steps(sc, df, claimed_success=True)
    assert not success and clear == 0.0
    assert any("collision" in p for p in problems)
    assert any("claimed success=True" in p for p in problems)


def test_swept_check_between_poses():
    # a point the chassis passes over between two recorded poses 3 m apart
    pts = np.array([[1.5, 0.0, 0.0, 0.0]])
    sc = ns.Scenario("gap", ns.Mission([-10, 0, 0, 0], [[20, 0, 0, 0]]), obstacle_points=pts)
    df = pd.DataFrame(dict(t=[0, 0.1], x=[-2.5, 5.5], y=[0.0, 0.0], phi=[0.0, 0.0],
                           v=[0.0, 0.0], a0=[0.0, np.nan], a1=[0.0, np.nan]))
    _, _, problems = verify.verify_steps(sc, df)
    assert any("collision" in p for p in problems)


def test_replay_is_bit_identical(quick_dir):
    ok, msg = replay.replay(quick_dir, 1)
    assert ok, msg


def test_replay_reports_a_tampered_record(quick_dir, tmp_path):
    import shutil

    d = tmp_path / "exp5-3wp"
    shutil.copytree(quick_dir, d)
    f = d / "seeds" / "seed_0.csv"
    df = pd.read_csv(f, float_precision="round_trip")  # the default parser may be 1 ulp off,
    df.loc[7, "x"] += 1e-9  # which would rewrite the earlier rows too
    df.to_csv(f, index=False)
    ok, msg = replay.replay(d, 0)
    assert not ok and "differs from step 7" in msg


def test_interrupted_run_resumes(tmp_path):
    out = tmp_path / "out"
    cmd = [PY, "-m", "nnsample", "run", "exp2-nn522-25m", "--quick", "--seeds", "6", "--out",
           str(out)]
    p = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    seeds = out / "exp2-nn522-25m" / "seeds"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(seeds.glob("seed_*.json"))) < 2:
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    p.wait(timeout=60)
    done = {f.stem for f in seeds.glob("seed_*.json")}
    assert done and not list(seeds.glob("*.tmp*"))
    for s in done:  # every finished seed is complete and readable
        json.loads((seeds / f"{s}.json").read_text())
        assert len(pd.read_csv(seeds / f"{s}.csv")) > 1
    mtimes = {s: (seeds / f"{s}.json").stat().st_mtime for s in done}
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    summary = pd.read_csv(out / "exp2-nn522-25m" / "summary.csv")
    assert sorted(summary["seed"]) == list(range(6))
    assert all((seeds / f"{s}.json").stat().st_mtime == m for s, m in mtimes.items())


MPPI_RECORD = REPO / "data" / "mppi" / "verification.csv"
MPPI_COMMITTED = sorted(p for b in ("equal-time", "equal-steps")
                        for p in (REPO / "data" / "mppi" / b).glob("exp*")
                        if (p / "seeds").is_dir() and (p / "run.json").exists())


@pytest.mark.skipif(not MPPI_RECORD.exists(), reason="no committed MPPI verification record")
@pytest.mark.parametrize("d", MPPI_COMMITTED, ids=[f"{p.parent.name}-{p.name}" for p in MPPI_COMMITTED])
def test_committed_mppi_results_verify(d):
    """The MPPI peer's committed runs through the same verifier: claims, limits and the plant
    equation hold everywhere; the verdicts (contacts included) equal ``data/mppi/verification.csv``."""
    record = pd.read_csv(MPPI_RECORD).set_index(["budget", "scenario", "seed"])
    for v in verify.verify_dir(d):
        print(v.line())
        assert not any(w in p for p in v.problems for w in verify.LIMIT_WORDS), v.line()
        rec = record.loc[(d.parent.name, v.name, v.seed)]
        assert bool(rec["ok"]) == v.ok and bool(rec["success"]) == v.success, v.line()


@pytest.mark.parametrize("name,accepted", [("exp1", True), ("exp3-explicit", False)])
def test_runs_made_before_the_collision_field(tmp_path, ti_cpu, name, accepted):
    """A run.json without PlannerConfig.collision was made with the paper's check at the samples:
    resuming it is fine without obstacle points (the check makes no difference there) and refused
    with them (it would mix two collision checks in one result)."""
    import shutil

    shutil.copytree(REPO / "data" / name, tmp_path / name)
    meta = json.loads((tmp_path / name / "run.json").read_text())
    meta["settings"]["config"].pop("collision", None)
    (tmp_path / name / "run.json").write_text(json.dumps(meta))
    if accepted:
        runner.run_experiment(name, seeds=10, out=tmp_path, progress=False)  # nothing left to run
    else:
        with pytest.raises(ValueError, match="other settings"):
            runner.run_experiment(name, seeds=10, out=tmp_path, progress=False)


def test_fast_math_recordings_are_told_apart_by_commit():
    """A run recorded before the kernels went IEEE (fast math: its rounding depends on the CPU)
    is named as such when its replay differs; one recorded from that commit on is not."""
    assert replay.fast_math_recording({"git_commit": "a35f739"}) is True
    assert replay.fast_math_recording({"git_commit": replay.IEEE_SINCE + "+dirty"}) is False
    assert replay.fast_math_recording({"git_commit": "0000000"}) is None
    assert replay.fast_math_recording({}) is None
