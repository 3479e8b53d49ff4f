"""The committed RRT runs in the one store's layout: the records hold exactly the rows of the
table they were converted from (``data/rrt/<experiment>/paths.csv`` and ``summary.csv`` at
d4e9589), and they load back through the one loader, :func:`nnsample.experiments.store.load_run`."""

import hashlib

import pandas as pd
import pytest

from nnsample.baselines.rrt.config import COMBINATIONS, SUMMARY_COLUMNS
from nnsample.common.paths import REPO
from nnsample.experiments import store
from nnsample.experiments.rrt import protocol as experiments
from nnsample.experiments.store import record_path

DATA = REPO / "data" / "rrt"

#: sha256 and rows of the tables the records were converted from (d4e9589)
OLD = {
    # exp1 was rerun from a clean clone at d705b9f: the same 120 paths byte for byte, its own
    # summary (the plan times, three max_steer_rate_ratio values of order 1e-12)
    "exp1": ("065b703807d4630864c06d1689c5fdd8eb5846aefc22f336a41750b0021449f9", 106776,
             "91d3a802820f24fcda8d3041db8446320a7b80307184cef4379dd68195333d0f"),
    "exp5-3wp": ("18c9d8903a47526cb5769da1b6580bc623be5961a3029824806cb0d912ab9b0c", 235178,
                 "336ed303869dc7a3537430b9ddfe83cd82476654ef51a947bed9686297ed954c"),
    "exp5-2wp": ("a4abe702c86219dcb56d159b4a5c201865d75b59951cff54a3fd9ac158548396", 173426,
                 "aa624148707153e521988c17e3699b75ee07c21ae3c79d9b319cd692886fae53"),
}


def old_paths_text(d) -> tuple[str, int]:
    """The old ``paths.csv`` text rebuilt from the records: the key columns before every line,
    in the order of COMBINATIONS, then seed."""
    head = "planner,space,seed,"
    parts, rows = [], 0
    for planner, space in COMBINATIONS:
        group = experiments.group_name(planner, space)
        for row, csv in store.records(d, group):
            lines = csv.read_text().splitlines(keepends=True)
            if not parts:
                parts.append(head + lines[0])
            parts.extend(f"{planner},{space},{row['seed']},{line}" for line in lines[1:])
            rows += len(lines) - 1
    return "".join(parts), rows


@pytest.mark.parametrize("exp", sorted(OLD))
def test_records_rebuild_the_old_tables_byte_for_byte(exp):
    d = DATA / exp
    paths_sha, rows, summary_sha = OLD[exp]
    text, n = old_paths_text(d)
    assert n == rows
    assert hashlib.sha256(text.encode()).hexdigest() == paths_sha
    summary = (d / "summary.csv").read_bytes()
    assert hashlib.sha256(summary).hexdigest() == summary_sha
    rebuilt = experiments.stored_rows(d).to_csv(index=False,
                                                 float_format=experiments.SUMMARY_FORMAT)
    assert rebuilt.encode() == summary  # summary.csv is the records' summary rows
    assert not (d / "paths.csv").exists()  # the paths live in the records only


def test_committed_runs_load_back_with_spot_checks():
    run = store.load_run(DATA / "exp1")
    summary, paths = run.summary, experiments.paths(run)
    assert list(summary.columns) == SUMMARY_COLUMNS and len(summary) == 120
    assert len(paths) == OLD["exp1"][1]
    first = paths.iloc[0]  # the old table's first row
    assert (first.planner, first.space, first.seed) == ("RRT", "se2", 0)
    assert first[["t", "x", "y", "phi", "v", "a0"]].tolist() == [0.0, 0.0, 0.0, 0.0, 1.38889,
                                                                 -1.47268]
    assert pd.isna(first.a1) and first.waypoint == 0
    row = summary.iloc[0]
    assert (row.success, row.iterations, row.path_len_m, row.cusps) == (True, 6, 14.9361, 4)
    # the records of one key are that key's rows, in order
    one = paths[(paths.planner == "SST") & (paths.space == "control") & (paths.seed == 7)]
    rec = pd.read_csv(record_path(DATA / "exp1", 7, "SST-control").with_suffix(".csv"))
    pd.testing.assert_frame_equal(one.drop(columns=["planner", "space", "seed"])
                                  .reset_index(drop=True), rec)
    for exp in ("exp5-3wp", "exp5-2wp"):
        run = store.load_run(DATA / exp)
        s, p = run.summary, experiments.paths(run)
        assert len(s) == 120 and len(p) == OLD[exp][1]
        assert p.groupby(["planner", "space", "seed"], sort=False).ngroups == 120
