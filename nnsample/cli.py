"""The command line, in one place: ``python -m nnsample {run,sweep,study,reproduce,baselines,figures,
bench,benchmark,replay,verify,list,rrt,mppi,primitives}``.

Errors in the input (unknown scenario, ``--seeds 0``, an unwritable ``--out``, CUDA where there is
none) end with exit code 2 and one line on stderr.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from nnsample.common.paths import REPO
from nnsample.experiments import registry

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")


def _int_arg(s: str, minimum: int) -> int:
    what = "a positive" if minimum > 0 else "a non-negative"
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {what} integer, got {s!r}") from None
    if v < minimum:
        raise argparse.ArgumentTypeError(f"must be {what} integer, got {s!r}")
    return v


def _pos(s: str) -> int:
    return _int_arg(s, 1)


def _nonneg(s: str) -> int:
    return _int_arg(s, 0)


def _list_arg(s: str, conv, ok, what: str) -> list:
    try:
        out = [conv(v) for v in s.split(",")]
    except ValueError:
        out = []
    if not out or not all(ok(v) for v in out):
        raise argparse.ArgumentTypeError(f"must be {what} separated by commas, got {s!r}")
    return out


def _spacings(s: str) -> list[float]:
    return _list_arg(s, float, lambda v: 0.0 < v < 2.0, "numbers in (0, 2)")


def _counts(s: str) -> list[int]:
    return _list_arg(s, int, lambda v: v >= 4, "integers >= 4")


def _bench_parser(sub) -> None:
    from nnsample.experiments.bench import NETS

    b = sub.add_parser("bench", help="benchmarks (speed only)")
    bs = b.add_subparsers(dest="bench_cmd", required=True, parser_class=type(b))

    def common(p, n=20480, horizon=200):
        p.add_argument("--n", type=_pos, default=n)
        p.add_argument("--horizon", type=_pos, default=horizon)
        p.add_argument("--arch", choices=["cpu", "cuda"])
        p.add_argument("--threads", type=_pos)
        p.add_argument("--lanes", type=_pos, default=None)
        p.add_argument("--nn", choices=list(NETS), default="522")
        p.add_argument("--out", type=Path)
        p.add_argument("--collision", choices=["swept", "samples"], default="swept",
                       help="collision check: also between the samples (default) or at them only")

    k = bs.add_parser("kernel", help="one batch of rollouts over fixed random theta")
    common(k)
    k.add_argument("--obstacles", type=_nonneg, default=0)
    k.add_argument("--reps", type=_pos, default=5)
    k.add_argument("--no-reference", action="store_true")
    nmp = bs.add_parser("numpy", help="the same rollouts through the NumPy twin, and one plan()")
    common(nmp)
    nmp.add_argument("--obstacles", type=_nonneg, default=20)
    nmp.add_argument("--restarts", type=_pos, default=15)
    c = bs.add_parser("closed-loop", help="tau_a over closed loops at the paper's settings")
    common(c)
    c.add_argument("--experiment", default="exp2-nn522")
    c.add_argument("--seeds", type=_pos, default=1)
    c.add_argument("--restarts", type=_pos, default=15)
    c.add_argument("--no-early-exit", action="store_true")
    c.add_argument("--max-steps", type=_pos)
    c.add_argument("--no-reference", action="store_true",
                   help="skip timing the C reference before and after the closed loops")
    pr = bs.add_parser("profile", help="where tau_a goes, per control step: kernel (drawing, "
                       "rollouts), host, lane occupancy, how the rollouts end")
    pr.add_argument("--experiment", default="exp2-nn522")
    pr.add_argument("--seeds", type=_pos, default=1)
    pr.add_argument("--max-steps", type=_pos, help="stop each closed loop after this many steps")
    pr.add_argument("--lanes", type=_pos, default=None)
    pr.add_argument("--arch", choices=["cpu", "cuda"])
    pr.add_argument("--threads", type=_pos)
    pr.add_argument("--out", type=Path)
    pr.add_argument("--per-step", action="store_true", help="one row per control step")
    co = bs.add_parser("compile", help="cold compile seconds of a kernel variant under nnsample's "
                       "Taichi options and others, and whether its results stay identical")
    co.add_argument("--nn", choices=list(NETS), default="522")
    co.add_argument("--lanes", type=_pos, default=None)
    co.add_argument("--collision", choices=["swept", "samples"], default="swept")
    co.add_argument("--fast-math", action="store_true",
                    help="Taichi's defaults (fast math), with and without its optimisation passes")
    co.add_argument("--arch", choices=["cpu"])
    co.add_argument("--threads", type=_pos)
    co.add_argument("--out", type=Path)
    s = bs.add_parser("scaling", help="tau_a against n, H, obstacle points and network size")
    common(s)
    s.add_argument("--steps", type=_pos, default=15, help="closed-loop steps per point")
    s.add_argument("--obstacles", type=_counts, default=None, metavar="M1,M2,...",
                   help="only the obstacle curve: experiment 5 with M points of its lot "
                        "(bench.lot_outline), whole missions, ratios to the first M")
    s.add_argument("--experiment", default="exp5-3wp",
                   help="exp5-3wp or exp5-2wp with --obstacles; commonroad:FILE with --spacing")
    s.add_argument("--spacing", type=_spacings, default=None, metavar="S1,S2,...",
                   help="only the CommonRoad curve: the scene's points every S m (S < 2)")
    s.add_argument("--seeds", type=_pos, default=1)
    s.add_argument("--rounds", type=_pos, default=1,
                   help="repeat the curve, interleaved, in this process (tau_a: the mean)")
    s.add_argument("--max-steps", type=_pos, help="stop each closed loop after this many steps")
    s.add_argument("--no-prefilter", action="store_true",
                   help="one grid cell: every point scanned at every step")
    a = bs.add_parser("all", help="every benchmark with its defaults, CSVs into --out (a folder)")
    a.add_argument("--arch", choices=["cpu", "cuda"])
    a.add_argument("--threads", type=_pos)
    a.add_argument("--out", type=Path, default=REPO / "data" / "bench")
    a.add_argument("--quick", action="store_true")
    a.add_argument("--skip-kernel", action="store_true", help="only closed-loop and scaling")
    a.add_argument("--only-kernel", action="store_true", help="only kernel and numpy")


_positive_int = _pos


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        sys.stderr.write(f"nnsample: error: {message}\n")
        sys.exit(2)


RRT_DOC = """``python -m nnsample rrt``: the OMPL RRT baselines (:mod:`nnsample.baselines.rrt`); the same
runs as ``python -m nnsample run NAME --planner rrt [--rrt-planners P]``.

``python -m nnsample rrt --experiment exp1|exp5-3wp|exp5-2wp --seeds 10 [--planners P] [--out DIR]``
runs the planners/spaces ``P`` -- ``all`` (every one of
:data:`nnsample.baselines.rrt.COMBINATIONS`, the default), ``geometric``, ``control`` (the
kinodynamic RRT, SST and KPIECE1) or a comma list such as ``SST/control,RRT/reedsshepp`` -- for
seeds ``0 .. seeds-1`` into the one store's layout (:mod:`nnsample.experiments.store`) under
``DIR/rrt/<experiment>/``: one record per planner, space and seed
(``seeds/<planner>-<space>/seed_K.csv``, the path, CoG pose per sample; ``seed_K.json``, its
summary row), written as each run finishes, then ``summary.csv`` and ``run.json`` rebuilt; stored
records of the planners not run are kept.  ``--resume`` reuses stored records made with the same
settings (a stopped run resumes per seed).

``python -m nnsample rrt --tune [--tune-seeds 100,101,102] [--tune-experiments exp1,exp5-2wp]``
tunes the kinodynamic planners and calibrates their iteration budgets to the control RRT's time
(:func:`nnsample.baselines.rrt.tune_kinodynamic`), writing ``DIR/rrt/kinodynamic_tuning.csv`` and
``kinodynamic_budget.csv``.  Bad input raises ``ValueError`` naming the field.
"""


def _rrt_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "rrt", help="RRT baselines on OMPL (RRT, RRT*, RRTConnect on SE(2)/Dubins/Reeds-Shepp; "
                    "kinodynamic RRT, SST, KPIECE1) for experiments 1 and 5",
        description=RRT_DOC, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--experiment", default=None, help="exp1, exp5-3wp or exp5-2wp")
    p.add_argument("--seeds", type=int, default=10, help="seeds 0 .. N-1 per planner and space")
    p.add_argument("--out", default="data", help="output folder (writes OUT/rrt/<experiment>/)")
    p.add_argument("--planners", default="all",
                   help="all, geometric, control, or a comma list of PLANNER/SPACE")
    p.add_argument("--iterations", type=int, default=None,
                   help="RRT / RRTConnect iterations per waypoint segment (default: RRTConfig)")
    p.add_argument("--rrtstar-iterations", type=int, default=None,
                   help="RRT* iterations per waypoint segment")
    p.add_argument("--control-iterations", type=int, default=None,
                   help="kinodynamic RRT iterations per waypoint segment")
    p.add_argument("--sst-iterations", type=int, default=None,
                   help="SST iterations per waypoint segment")
    p.add_argument("--kpiece-iterations", type=int, default=None,
                   help="KPIECE1 iterations per waypoint segment")
    p.add_argument("--resume", action="store_true",
                   help="reuse stored records made with the same settings")
    p.add_argument("--tune", action="store_true",
                   help="tune the kinodynamic planners and calibrate their budgets instead")
    p.add_argument("--tune-seeds", default="100,101,102", help="seeds of --tune (comma list)")
    p.add_argument("--tune-experiments", default="exp1,exp5-2wp",
                   help="experiments of --tune (comma list)")
    p.add_argument("--quiet", action="store_true", help="no per-run progress lines")
    return p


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
    r.add_argument("--planner", choices=list(registry.PLANNERS), default="nn",
                   help="nn (the NN sampler), mppi (the peer) or rrt (the OMPL planners "
                        "--rrt-planners, into DIR/rrt/NAME; resumes unless --force)")
    r.add_argument("--rrt-planners", default="all",
                   help="with --planner rrt: all, geometric, control or PLANNER/SPACE,...")
    r.add_argument("--budget", choices=["equal-time", "equal-steps"], default="equal-time",
                   help="MPPI's budget (with --planner mppi), into data/mppi/<budget>/NAME: "
                        "where NAME has tuned settings (data/mppi/tuning/tuned.csv, experiments "
                        "1, 2, 4, 5) the tuned config at the calibrated K of budgets.csv, as "
                        "'mppi protocol' runs it (--quick: K = 256); elsewhere the untuned "
                        "MPPIConfig defaults (equal-steps: K = 4096)")
    r.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="override a field of the planner's config, e.g. --set reach_rank=any "
                        "--set n=4096 (PlannerConfig), --set K=1024 (MPPIConfig, with --planner "
                        "mppi: any scene, no calibrated budget needed; the tuned settings "
                        "where NAME has them); results go to "
                        "DIR/NAME--FIELD-VALUE")
    r.add_argument("--scheduler", nargs="?", const="local", default=None, metavar="ADDRESS",
                   help="one Dask task per seed on the scheduler at ADDRESS (tcp://host:8786); "
                        "without ADDRESS a LocalCluster here, one worker per core")
    bm = sub.add_parser("benchmark", help="the CommonRoad benchmark: the NN sampler (with and "
                        "without a safety margin) and CommonRoad's reactive planner on the scenes of "
                        "data/commonroad/benchmark/, solved by CommonRoad's own checks (resumable)")
    bm.add_argument("suite", choices=["commonroad"])
    bm.add_argument("--scenes", type=lambda s: [x for x in s.split(",") if x],
                    help="comma list of scene names (MANIFEST.csv's file stems; default: all, "
                         "--quick: two short ones)")
    bm.add_argument("--planners", type=lambda s: [x for x in s.split(",") if x],
                    help="comma list of variants: nn, nn-margin-0.3, reactive (default: all)")
    bm.add_argument("--seeds", type=_positive_int, default=1)
    bm.add_argument("--quick", action="store_true",
                    help="the planners' quick settings on two short scenes, into tmp/quick/")
    bm.add_argument("--out", type=Path, help="the benchmark's folder (default "
                    "data/benchmark/commonroad)")
    bm.add_argument("--force", action="store_true")
    bm.add_argument("--scheduler", nargs="?", const="local", default=None, metavar="ADDRESS",
                    help="one Dask task per seed on the scheduler at ADDRESS; without ADDRESS a "
                         "LocalCluster here")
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
                        "scored by the declared rule (nnsample.studies.fidelity)")
    sy.add_argument("readings", nargs="*", help="names of nnsample.studies.study.READINGS or "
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
    rl.add_argument("--steps", type=_positive_int, help="only the first STEPS control steps")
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
    mp = sub.add_parser("mppi", help="the MPPI peer: tune (CMA-ES, data/mppi/tuning/), calibrate "
                        "its budgets, run the protocol (resumable), verify it")
    mp.add_argument("action", choices=["tune", "calibrate", "protocol", "verify"])
    mp.add_argument("--quick", action="store_true", help="tiny budget, outputs under tmp/quick")
    mp.add_argument("--experiments", nargs="*", default=None)
    mp.add_argument("--seeds", type=_positive_int, default=10)
    pr = sub.add_parser("primitives", help="offline-encoded motion primitives: train the library "
                        "and its certificates (data/primitives/), or sweep N_restarts with and "
                        "without them (resumable per seed)")
    pr.add_argument("action", choices=["train", "sweep"])
    pr.add_argument("--n", type=_positive_int, default=None,
                    help="train: candidates per iteration (default primitives.TRAIN_N)")
    pr.add_argument("--iterations", type=_positive_int, default=None,
                    help="train: iterations per network (default primitives.TRAIN_ITERATIONS)")
    pr.add_argument("--restarts", type=lambda s: _list_arg(s, int, lambda v: v >= 1,
                                                           "positive integers"),
                    default=None, metavar="R1,R2,...", help="sweep: N_restarts values, in order "
                    "(default 3,15,5,1)")
    pr.add_argument("--experiments", nargs="*", default=None, help="sweep: scenarios")
    pr.add_argument("--seeds", type=_positive_int, default=10)
    pr.add_argument("--quick", action="store_true", help="sweep: n = 512, under tmp/quick")
    pr.add_argument("--out", type=Path, help="output folder (default data/primitives)")
    pr.add_argument("--threads", type=_positive_int)
    pr.add_argument("--no-verify", action="store_true", help="sweep: skip the verifier")
    _bench_parser(sub)
    _rrt_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.cmd == "list":
            from nnsample.world import scenarios

            for name in scenarios.names():
                print(f"{name:18s} {scenarios.get(name).description}")
            return 0
        if args.cmd == "run":
            from nnsample.experiments import runner, store
            from nnsample.world import scenarios

            names = scenarios.names() if args.name == "all" else [args.name]
            overrides = store.parse_overrides(args.set, args.planner)
            entry = registry.get(args.planner)
            if entry.report is not None:  # an offline planner with its own table per experiment
                for name in names:
                    entry.run_and_report(name, args.seeds, args.out or REPO / "data", overrides,
                                         args.force, planners=args.rrt_planners)
                return 0
            for name in names:
                d = runner.run_experiment(name, seeds=args.seeds, quick=args.quick, arch=args.arch,
                                          out=args.out, force=args.force, planner=args.planner,
                                          threads=args.threads, overrides=overrides,
                                          budget=args.budget, scheduler=args.scheduler)
                print(d)
            return 0
        if args.cmd == "benchmark":
            from nnsample.studies import commonroad_benchmark

            return commonroad_benchmark.main(args.scenes, args.planners, args.seeds, args.quick,
                                             args.out, args.force, args.scheduler)
        if args.cmd == "sweep":
            from nnsample.experiments import runner

            return runner.sweep_main(args.name, args.grid, args.seeds, scheduler=args.scheduler,
                                      quick=args.quick, out=args.out, force=args.force,
                                      arch=args.arch, threads=args.threads)
        if args.cmd == "study":
            from nnsample.studies import study

            return study.main(args.readings, seeds=args.seeds, out=args.out, write=args.write,
                              quick=args.quick, scenarios=args.scenarios, stage=args.stage)
        if args.cmd == "replay":
            from nnsample.experiments import replay

            ok, msg = replay.replay(args.dir, args.seed, args.steps)
            print(msg)
            return 0 if ok else 1
        if args.cmd == "verify":
            from nnsample.world import verify

            return verify.main(args.dir, args.names, args.write)
        if args.cmd == "reproduce":
            from nnsample.experiments import reproduce

            return reproduce.main(seeds=args.seeds, skip_runs=args.skip_runs, only=args.only)
        if args.cmd == "baselines":
            from nnsample.experiments import reproduce

            return reproduce.baselines(seeds=args.seeds)
        if args.cmd == "figures":
            from nnsample.experiments import reproduce

            return reproduce.figures(args.only)
        if args.cmd == "mppi":
            from nnsample.experiments.mppi import protocol

            return protocol.main(args.action, quick=args.quick, experiments=args.experiments,
                                 seeds=args.seeds)
        if args.cmd == "primitives":
            from nnsample.nn import primitives
            from nnsample.studies import primitives as primitive_study

            if args.action == "train":
                return primitives.train_main(n=args.n or primitives.TRAIN_N,
                                             iterations=args.iterations
                                             or primitives.TRAIN_ITERATIONS,
                                             out=args.out or primitives.DATA,
                                             threads=args.threads)
            return primitive_study.main(restarts=tuple(args.restarts or primitive_study.RESTARTS),
                                        seeds=args.seeds, quick=args.quick, out=args.out,
                                        experiments=tuple(args.experiments
                                                          or primitive_study.EXPERIMENTS),
                                        threads=args.threads, verify=not args.no_verify)
        if args.cmd == "bench":
            from nnsample.experiments import bench

            return bench.main(args)
        if args.cmd == "rrt":
            from nnsample.experiments.rrt.protocol import cli_main

            return cli_main(args)
    except (ValueError, RuntimeError) as exc:
        sys.stderr.write(f"nnsample: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("nnsample: interrupted; finished seeds are saved, rerun to resume\n")
        return 130
    return 0
