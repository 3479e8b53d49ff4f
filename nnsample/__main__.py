"""Command line: ``python -m nnsample {run,sweep,study,reproduce,baselines,figures,bench,replay,verify,list}``

Errors in the input (unknown scenario, ``--seeds 0``, an unwritable ``--out``, CUDA where there is
none) end with exit code 2 and one line on stderr.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")


def _positive_int(s: str) -> int:
    from .bench import _pos

    return _pos(s)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        sys.stderr.write(f"nnsample: error: {message}\n")
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m nnsample", description=__doc__)
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    r = sub.add_parser("run", help="run an experiment (or 'all') over seeds")
    r.add_argument("name")
    r.add_argument("--seeds", type=_positive_int, default=10)
    r.add_argument("--quick", action="store_true")
    r.add_argument("--arch", choices=["cpu", "cuda"])
    r.add_argument("--threads", type=_positive_int)
    r.add_argument("--out", type=Path)
    r.add_argument("--force", action="store_true")
    r.add_argument("--planner", choices=["nn", "mppi"], default="nn")
    r.add_argument("--budget", choices=["equal-time", "equal-steps"], default="equal-time",
                   help="MPPI's budget (with --planner mppi): data/mppi/<budget>/NAME")
    r.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="override a PlannerConfig field, e.g. --set reach_rank=any --set n=4096; "
                        "results go to DIR/NAME--FIELD-VALUE")
    r.add_argument("--scheduler", nargs="?", const="local", default=None, metavar="ADDRESS",
                   help="one Dask task per seed on the scheduler at ADDRESS (tcp://host:8786); "
                        "without ADDRESS a LocalCluster here, one worker per core")
    sw = sub.add_parser("sweep", help="a grid of PlannerConfig values, each variant stored as "
                        "run --set stores it, all (variant, seed) tasks on one cluster")
    sw.add_argument("name")
    sw.add_argument("--grid", action="append", default=[], required=True,
                    metavar="FIELD=V1,V2", help="values of one field (layers: 5,2,2;5,10,2); "
                    "several --grid: their cartesian product")
    sw.add_argument("--seeds", type=_positive_int, default=10)
    sw.add_argument("--scheduler", nargs="?", const="local", default=None, metavar="ADDRESS",
                    help="as for run; without --scheduler the seeds run here, one by one")
    sw.add_argument("--quick", action="store_true")
    sw.add_argument("--out", type=Path)
    sw.add_argument("--force", action="store_true")
    sw.add_argument("--arch", choices=["cpu", "cuda"])
    sw.add_argument("--threads", type=_positive_int)
    sy = sub.add_parser("study", help="the fidelity study: readings on experiments 1 and 2, "
                        "scored by the declared rule (nnsample.fidelity)")
    sy.add_argument("readings", nargs="*", help="names of nnsample.study.READINGS or "
                    "FIELD=VALUE,FIELD=VALUE (default: all named readings)")
    sy.add_argument("--seeds", type=_positive_int, default=5)
    sy.add_argument("--quick", action="store_true")
    sy.add_argument("--out", type=Path, help="run store (default tmp/study)")
    sy.add_argument("--write", type=Path, help="the study table, e.g. data/fidelity_study.csv")
    sy.add_argument("--scenarios", nargs="*", help="default: the calibration set")
    sy.add_argument("--stage", default="", help="a label stored in every row (the study's stage)")
    sub.add_parser("list", help="list the scenarios")
    rl = sub.add_parser("replay", help="rerun one stored seed and compare with its records")
    rl.add_argument("dir", type=Path)
    rl.add_argument("--seed", type=int, required=True)
    vf = sub.add_parser("verify", help="check stored runs with independent geometry (shapely)")
    vf.add_argument("dir", type=Path)
    vf.add_argument("names", nargs="*")
    vf.add_argument("--write", type=Path, help="store the verdicts as CSV")
    rp = sub.add_parser("reproduce", help="every experiment at the paper's hyperparameters, then "
                        "the notebooks")
    rp.add_argument("--seeds", type=_positive_int, default=10)
    rp.add_argument("--skip-runs", action="store_true", help="only execute the notebooks")
    rp.add_argument("--only", nargs="*", default=None, help="notebooks whose name contains one of these")
    bl = sub.add_parser("baselines", help="the RRT protocol and the MPPI peer into data/ (resumable)")
    bl.add_argument("--seeds", type=_positive_int, default=10)
    fg = sub.add_parser("figures", help="execute every notebook in full mode from the committed results")
    fg.add_argument("--only", nargs="*", default=None, help="notebooks whose name contains one of these")
    from . import bench

    bench.add_parser(sub)
    try:
        from . import cli_rrt

        cli_rrt.add_parser(sub)
    except ImportError:
        pass
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.cmd == "list":
            from . import scenarios

            for name in scenarios.names():
                print(f"{name:18s} {scenarios.get(name).description}")
            return 0
        if args.cmd == "run":
            from . import runner, scenarios

            names = scenarios.names() if args.name == "all" else [args.name]
            overrides = runner.parse_overrides(args.set)
            for name in names:
                d = runner.run_experiment(name, seeds=args.seeds, quick=args.quick, arch=args.arch,
                                          out=args.out, force=args.force, planner=args.planner,
                                          threads=args.threads, overrides=overrides,
                                          budget=args.budget, scheduler=args.scheduler)
                print(d)
            return 0
        if args.cmd == "sweep":
            from . import cluster

            return cluster.sweep_main(args.name, args.grid, args.seeds, scheduler=args.scheduler,
                                      quick=args.quick, out=args.out, force=args.force,
                                      arch=args.arch, threads=args.threads)
        if args.cmd == "study":
            from . import study

            return study.main(args.readings, seeds=args.seeds, out=args.out, write=args.write,
                              quick=args.quick, scenarios=args.scenarios, stage=args.stage)
        if args.cmd == "replay":
            from . import replay

            ok, msg = replay.replay(args.dir, args.seed)
            print(msg)
            return 0 if ok else 1
        if args.cmd == "verify":
            from . import verify

            return verify.main(args.dir, args.names, args.write)
        if args.cmd == "reproduce":
            from . import reproduce

            return reproduce.main(seeds=args.seeds, skip_runs=args.skip_runs, only=args.only)
        if args.cmd == "baselines":
            from . import reproduce

            return reproduce.baselines(seeds=args.seeds)
        if args.cmd == "figures":
            from . import reproduce

            return reproduce.figures(args.only)
        if args.cmd == "bench":
            from . import bench

            return bench.main(args)
        if args.cmd == "rrt":
            from . import cli_rrt

            return cli_rrt.main(args)
    except (ValueError, RuntimeError) as exc:
        sys.stderr.write(f"nnsample: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("nnsample: interrupted; finished seeds are saved, rerun to resume\n")
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
