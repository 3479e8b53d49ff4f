"""The cold start of issue 28: seconds from ``ns.init()`` to the first applied control of a
closed loop (experiment 1, the paper's hyperparameters), with whatever Taichi cache is in place.

Usage, with the cache emptied as a newcomer has it::

    mv ~/.cache/taichi ~/.cache/taichi.bak
    python scripts/cold_start.py --label "empty cache" --out data/bench/cold_start.csv
    python scripts/cold_start.py --label "warm cache" --out data/bench/cold_start.csv
    rm -rf ~/.cache/taichi && mv ~/.cache/taichi.bak ~/.cache/taichi

Appends one row (commit, machine, the seconds) to ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--label", required=True, help="what the cache held, e.g. 'empty cache'")
    ap.add_argument("--scenario", default="exp1")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    t0 = time.perf_counter()
    import nnsample as ns
    from nnsample.experiments.provenance import git_commit

    t1 = time.perf_counter()
    info = ns.init()
    sc = ns.scenarios.get(args.scenario).with_(time_limit_s=0.1)  # one control step
    res = ns.simulate(sc, ns.PlannerConfig(), seed=0)
    t2 = time.perf_counter()
    row = dict(commit=git_commit(), device=info.device, cache=args.label, scenario=args.scenario,
               import_s=round(t1 - t0, 2), first_control_after_init_s=round(t2 - t1, 2),
               first_step_tau_a_s=round(float(res.steps["tau_a_s"].iloc[0]), 3))
    print(row)
    if args.out:
        new = not args.out.exists()
        with args.out.open("a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(row))
            if new:
                w.writeheader()
            w.writerow(row)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
