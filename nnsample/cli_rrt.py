"""``python -m nnsample rrt``: the OMPL RRT baselines of issue 4 (:mod:`nnsample.baselines.rrt`).

``python -m nnsample rrt --experiment exp1|exp5-3wp|exp5-2wp --seeds 10 [--out DIR]`` runs every
planner/space of :data:`nnsample.baselines.rrt.COMBINATIONS` for seeds ``0 .. seeds-1`` and writes
``DIR/rrt/<experiment>/summary.csv`` (one row per planner, space and seed), ``paths.csv`` (the
paths, CoG pose per sample) and ``config.json``.  Bad input raises ``ValueError`` naming the field.
"""

from __future__ import annotations

import argparse


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "rrt", help="RRT baselines on OMPL (RRT, RRT*, RRTConnect on SE(2)/Dubins/Reeds-Shepp, "
                    "control RRT) for experiments 1 and 5",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--experiment", required=True, help="exp1, exp5-3wp or exp5-2wp")
    p.add_argument("--seeds", type=int, default=10, help="seeds 0 .. N-1 per planner and space")
    p.add_argument("--out", default="data", help="output folder (writes OUT/rrt/<experiment>/)")
    p.add_argument("--iterations", type=int, default=None,
                   help="RRT / RRTConnect iterations per waypoint segment (default: RRTConfig)")
    p.add_argument("--rrtstar-iterations", type=int, default=None,
                   help="RRT* iterations per waypoint segment")
    p.add_argument("--control-iterations", type=int, default=None,
                   help="control-RRT iterations per waypoint segment")
    p.add_argument("--quiet", action="store_true", help="no per-run progress lines")
    p.set_defaults(func=main)
    return p


def main(args) -> int:
    from .baselines import rrt

    if args.experiment not in rrt.EXPERIMENTS:
        raise ValueError(f"--experiment must be one of {', '.join(rrt.EXPERIMENTS)}, got "
                         f"{args.experiment!r}")
    if isinstance(args.seeds, bool) or not isinstance(args.seeds, int) or args.seeds < 1:
        raise ValueError(f"--seeds must be a positive integer, got {args.seeds!r}")
    kw = {}
    for name in ("iterations", "rrtstar_iterations", "control_iterations"):
        v = getattr(args, name, None)
        if v is not None:
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be a positive integer, got "
                                 f"{v!r}")
            kw[name] = v
    config = rrt.RRTConfig(**kw)
    summary, _ = rrt.run_experiment(args.experiment, seeds=args.seeds, config=config,
                                    out_dir=args.out, progress=not getattr(args, "quiet", False))
    agg = rrt.aggregate(summary)
    cols = ["planner", "space", "success_rate", "plan_time_s_median", "path_len_m_median",
            "cusps_median", "max_curvature_ratio_max", "max_steer_rate_ratio_median"]
    print(agg[cols].to_string(index=False))
    print(f"wrote {args.out}/rrt/{args.experiment}/summary.csv")
    return 0
