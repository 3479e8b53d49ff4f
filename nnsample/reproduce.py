"""``make reproduce``: every experiment at the paper's hyperparameters, then every notebook.

1. ``python -m nnsample run all --seeds 10`` into ``data/`` (resumes per seed after a stop);
2. the RRT baseline (``python -m nnsample rrt``) for experiments 1 and 5 into ``data/rrt/``,
   skipped where its ``summary.csv`` exists;
3. the benchmarks (``bench all``) into ``data/bench/``, skipped where ``kernel.csv`` exists;
4. the MPPI peer (``python -m nnsample run NAME --planner mppi --budget B``) for its five
   experiments at both budgets into ``data/mppi/<budget>/`` (resumes per seed; needs the
   ``mppi`` extra, which ``make`` installs);
5. every notebook executed in full mode (papermill), regenerating ``figures/`` and the tables
   under ``data/`` from the committed runs.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from . import runner, scenarios
from .paths import REPO


def main(seeds: int = 10, skip_runs: bool = False, skip_bench: bool = False,
         only: list[str] | None = None) -> int:
    t0 = time.perf_counter()
    if not skip_runs:
        for name in scenarios.names():
            runner.run_experiment(name, seeds=seeds, quick=False)
        print(f"runs done in {time.perf_counter() - t0:.0f} s", flush=True)
    if not skip_runs:
        from .baselines import rrt

        for exp in rrt.EXPERIMENTS:
            if not (REPO / "data" / "rrt" / exp / "summary.csv").exists():
                rrt.run_experiment(exp, seeds=seeds, out_dir=REPO / "data", progress=True)
    if not skip_runs:
        from .baselines import mppi

        for budget in mppi.BUDGETS:
            for exp in mppi.EXPERIMENTS:
                runner.run_experiment(exp, seeds=seeds, planner="mppi", budget=budget)
    if not skip_bench and not skip_runs and not (REPO / "data" / "bench" / "kernel.csv").exists():
        subprocess.run([sys.executable, "-m", "nnsample", "bench", "all", "--out",
                        str(REPO / "data" / "bench")], check=True)
    env = dict(os.environ, NNSAMPLE_QUICK="0", NNSAMPLE_REPO=str(REPO),
               TI_SKIP_VERSION_CHECK="ON", MPLBACKEND="Agg")
    env.pop("NNSAMPLE_OUT", None)
    import tempfile

    work = Path(tempfile.mkdtemp(prefix="nnsample-reproduce-"))
    failed = []
    for nb in sorted((REPO / "notebooks").glob("[0-9][0-9]_*.py")):
        if only and not any(o in nb.stem for o in only):
            continue
        ipynb = work / (nb.stem + ".ipynb")
        subprocess.run([sys.executable, "-m", "jupytext", "--quiet", "--to", "ipynb", "--output",
                        str(ipynb), str(nb)], check=True)
        r = subprocess.run([sys.executable, "-m", "papermill", "-k", "python3", "--cwd",
                            str(REPO / "notebooks"),
                            "-p", "QUICK", "False", str(ipynb), str(work / ("out-" + ipynb.name))],
                           env=env, check=False)
        print(f"{nb.name}: {'ok' if r.returncode == 0 else 'FAILED'}", flush=True)
        if r.returncode:
            failed.append(nb.name)
    print(f"reproduce finished in {time.perf_counter() - t0:.0f} s; failed: {failed or 'none'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
