"""``python -m nnsample rrt``: the OMPL RRT baselines (:mod:`nnsample.baselines.rrt`).

``python -m nnsample rrt --experiment exp1|exp5-3wp|exp5-2wp --seeds 10 [--planners P] [--out DIR]``
runs the planners/spaces ``P`` -- ``all`` (every one of
:data:`nnsample.baselines.rrt.COMBINATIONS`, the default), ``geometric``, ``control`` (the
kinodynamic RRT, SST and KPIECE1) or a comma list such as ``SST/control,RRT/reedsshepp`` -- for
seeds ``0 .. seeds-1`` and merges them, by (planner, space, seed), into
``DIR/rrt/<experiment>/summary.csv`` (one row per planner, space and seed), ``paths.csv`` (the
paths, CoG pose per sample) and ``config.json``; stored rows of the planners not run are kept.
``--resume`` reuses stored rows made with the same settings.

``python -m nnsample rrt --tune [--tune-seeds 100,101,102] [--tune-experiments exp1,exp5-2wp]``
tunes the kinodynamic planners and calibrates their iteration budgets to the control RRT's time
(:func:`nnsample.baselines.rrt.tune_kinodynamic`), writing ``DIR/rrt/kinodynamic_tuning.csv`` and
``kinodynamic_budget.csv``.  Bad input raises ``ValueError`` naming the field.
"""

from __future__ import annotations

import argparse


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "rrt", help="RRT baselines on OMPL (RRT, RRT*, RRTConnect on SE(2)/Dubins/Reeds-Shepp; "
                    "kinodynamic RRT, SST, KPIECE1) for experiments 1 and 5",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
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
                   help="reuse stored rows made with the same settings")
    p.add_argument("--tune", action="store_true",
                   help="tune the kinodynamic planners and calibrate their budgets instead")
    p.add_argument("--tune-seeds", default="100,101,102", help="seeds of --tune (comma list)")
    p.add_argument("--tune-experiments", default="exp1,exp5-2wp",
                   help="experiments of --tune (comma list)")
    p.add_argument("--quiet", action="store_true", help="no per-run progress lines")
    p.set_defaults(func=main)
    return p


def parse_planners(text: str) -> list[tuple[str, str]]:
    """``--planners``: ``all``, ``geometric``, ``control`` or ``PLANNER/SPACE,...``."""
    from .baselines import rrt

    groups = {"all": list(rrt.COMBINATIONS),
              "geometric": [c for c in rrt.COMBINATIONS if c[1] != "control"],
              "control": [c for c in rrt.COMBINATIONS if c[1] == "control"]}
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"--planners must be all, geometric, control or PLANNER/SPACE,..., got "
                         f"{text!r}")
    if text in groups:
        return groups[text]
    out = []
    for item in text.split(","):
        pair = tuple(item.strip().split("/"))
        if pair not in rrt.COMBINATIONS:
            valid = ", ".join(f"{p}/{s}" for p, s in rrt.COMBINATIONS)
            raise ValueError(f"--planners: {item.strip()!r} is not one of all, geometric, "
                             f"control, {valid}")
        if pair not in out:
            out.append(pair)
    return out


def _ints(name: str, text: str) -> tuple[int, ...]:
    try:
        vals = tuple(int(t) for t in str(text).split(","))
    except ValueError:
        raise ValueError(f"--{name} must be a comma list of non-negative integers, got "
                         f"{text!r}") from None
    if not vals or any(v < 0 for v in vals):
        raise ValueError(f"--{name} must be a comma list of non-negative integers, got {text!r}")
    return vals


def main(args) -> int:
    from .baselines import rrt

    quiet = getattr(args, "quiet", False)
    kw = {}
    for name in ("iterations", "rrtstar_iterations", "control_iterations", "sst_iterations",
                 "kpiece_iterations"):
        v = getattr(args, name, None)
        if v is not None:
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be a positive integer, got "
                                 f"{v!r}")
            kw[name] = v
    config = rrt.RRTConfig(**kw)
    if getattr(args, "tune", False):
        exps = tuple(e.strip() for e in str(args.tune_experiments).split(","))
        for e in exps:
            if e not in rrt.EXPERIMENTS:
                raise ValueError(f"--tune-experiments must be among "
                                 f"{', '.join(rrt.EXPERIMENTS)}, got {e!r}")
        seeds = _ints("tune-seeds", args.tune_seeds)
        _, budget = rrt.tune_kinodynamic(exps, seeds, config, out_dir=args.out,
                                         progress=not quiet)
        print(budget.to_string(index=False))
        print(f"wrote {args.out}/rrt/kinodynamic_tuning.csv and kinodynamic_budget.csv")
        return 0
    if args.experiment not in rrt.EXPERIMENTS:
        raise ValueError(f"--experiment must be one of {', '.join(rrt.EXPERIMENTS)}, got "
                         f"{args.experiment!r}")
    if isinstance(args.seeds, bool) or not isinstance(args.seeds, int) or args.seeds < 1:
        raise ValueError(f"--seeds must be a positive integer, got {args.seeds!r}")
    combos = parse_planners(getattr(args, "planners", "all"))
    summary, _ = rrt.run_experiment(args.experiment, seeds=args.seeds, config=config,
                                    combinations=combos, out_dir=args.out,
                                    progress=not quiet, resume=getattr(args, "resume", False))
    agg = rrt.aggregate(summary)
    cols = ["planner", "space", "success_rate", "plan_time_s_median", "path_len_m_median",
            "cusps_median", "max_curvature_ratio_max", "max_steer_rate_ratio_median"]
    print(agg[cols].to_string(index=False))
    print(f"merged into {args.out}/rrt/{args.experiment}/summary.csv")
    return 0
