"""The two budgets MPPI is compared at, per experiment.

The NN sampler's nominal work per control step is ``n N_restarts H = 20480 x 15 x 200``
rollout-steps, i.e. MPPI with ``K = 307200`` samples of ``H = 200``.  ``"equal-time"`` is the
``K`` whose control step takes the NN sampler's measured ``tau_a`` on the same experiment
(:data:`EQUAL_TIME_K`), ``"equal-steps"`` the largest ``K`` the CPU could afford for the whole
protocol (:data:`EQUAL_STEPS_K`); both are stated in ``run.json``.  An ``int`` is used as ``K``
directly.  :func:`nnsample.baselines.mppi.tuning.calibrate` measures the cost per step; notebook 13
shows the calibration (``data/mppi/calibration.csv``).  Those constants are the first peer's
(H = 200, default settings; its stored runs replay with them).

The tuned peer (:func:`tuned_config`, :func:`run_protocol`) takes its settings from
``data/mppi/tuning/tuned.csv`` and its K per budget from ``data/mppi/tuning/budgets.csv``, both
measured on this machine by :func:`calibrate_tuned`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

EXPERIMENTS = ("exp1", "exp2-nn522", "exp4", "exp5-3wp", "exp5-2wp")
BUDGETS = ("equal-steps", "equal-time")
#: NN sampler's nominal rollout-steps per control step (paper: n N_restarts H).
NN_NOMINAL_K = 20480 * 15

#: equal-time K per experiment: the power of two whose MPPI control step costs nearest the NN
#: sampler's tau_a on the same experiment (data/mppi/calibration.csv, data/bench/closed_loop.csv)
EQUAL_TIME_K = {"exp1": 4096, "exp2-nn522": 2048, "exp4": 4096, "exp5-3wp": 2048,
                "exp5-2wp": 2048}
#: equal-steps K: the NN's nominal 307200 rollouts per step are out of this CPU's reach; the largest
#: K whose whole protocol fitted.  Where it equals equal-time's K the two cells are one run
#: (:func:`storage_budget`).
EQUAL_STEPS_K = 4096
QUICK_K = 256


def resolve_budget(budget: str | int, quick: bool = False,
                   scenario: str | None = None) -> tuple[str, int]:
    """``(label, K)`` for a budget name (``"equal-time"`` is per experiment: ``scenario``) or an
    explicit positive ``K``."""
    if isinstance(budget, bool):
        raise ValueError(f"budget must be 'equal-steps', 'equal-time' or a positive int K, got "
                         f"{budget!r}")
    if isinstance(budget, int | np.integer):
        if int(budget) <= 0:
            raise ValueError(f"budget K must be a positive integer, got K={budget!r}")
        return f"K{int(budget)}", int(budget)
    if budget not in BUDGETS:
        raise ValueError(f"budget must be 'equal-steps', 'equal-time' or a positive int K, got "
                         f"{budget!r}")
    if quick:
        return budget, QUICK_K
    if budget == "equal-steps":
        return budget, EQUAL_STEPS_K
    if scenario not in EQUAL_TIME_K:
        raise ValueError(f"budget 'equal-time' is calibrated for the scenarios "
                         f"{sorted(EQUAL_TIME_K)} only, got scenario={scenario!r}; pass an int "
                         f"K as budget")
    return budget, EQUAL_TIME_K[scenario]


def storage_budget(budget: str, scenario: str, quick: bool = False) -> str:
    """The budget folder that holds the run of ``budget`` on ``scenario``: ``"equal-time"`` for
    ``"equal-steps"`` where both budgets give the same K (one run serves both cells)."""
    if not isinstance(budget, str) or budget not in BUDGETS:
        raise ValueError(f"budget must be 'equal-steps' or 'equal-time' for a stored run, got "
                         f"{budget!r}")
    if budget == "equal-steps" and scenario in EQUAL_TIME_K and \
            resolve_budget("equal-steps", quick)[1] == resolve_budget("equal-time", quick,
                                                                      scenario)[1]:
        return "equal-time"
    resolve_budget(budget, quick, scenario)  # validates
    return budget


# --- the tuned peer: settings from data/mppi/tuning/, budgets measured by calibrate_tuned -------
#: K values the tuned settings' control step is timed at, and the steps timed per K
CALIBRATION_KS = (256, 1024, 4096)
CALIBRATION_STEPS = 30
#: the ladder of equal-steps work (rollout-steps per control step, the same for every experiment)
#: and the time the equal-steps half of the protocol may take on this machine
EQUAL_STEPS_LADDER = tuple(102400 * 2 ** j for j in range(6))
PROTOCOL_HALF_S = 1500.0
#: settings of the picked row of tuning/tuned.csv that an MPPIConfig takes
TUNED_FIELDS = ("variant", "horizon", "lambda_", "sigma_rate", "sigma_a1", "w_goal", "w_heading",
                "w_speed", "w_rate", "w_action_seq", "support_pts", "kernel_sigma")


def tuned_settings(experiment: str, root: Path | None = None) -> dict:
    """The tuned settings of ``experiment``: the picked row of ``root/tuning/tuned.csv``
    (``root`` defaults to ``data/mppi``)."""
    import pandas as pd

    from ...paths import REPO

    path = Path(root or REPO / "data" / "mppi") / "tuning" / "tuned.csv"
    if not path.exists():
        raise ValueError(f"no tuned MPPI settings at {path}: run python -m nnsample mppi tune")
    df = pd.read_csv(path)
    row = df[(df["experiment"] == experiment) & df["picked"].astype(bool)]
    if row.empty:
        raise ValueError(f"{path} has no picked setting for experiment={experiment!r}")
    r = row.iloc[0]
    out = {f: r[f].item() if hasattr(r[f], "item") else r[f] for f in TUNED_FIELDS}
    out["variant"] = str(out["variant"])
    for f in ("horizon", "support_pts"):
        out[f] = int(out[f])
    return out


def tuned_config(experiment: str, K: int, budget: str, root: Path | None = None):
    """The tuned MPPIConfig of ``experiment`` at ``K`` samples, labelled ``budget``."""
    from .config import MPPIConfig

    return MPPIConfig(K=int(K), budget=budget, **tuned_settings(experiment, root))


def step_cost(experiment: str, cfg, steps: int = CALIBRATION_STEPS, seed: int = 0) -> float:
    """Mean wall time of one control step of ``cfg`` on ``experiment``'s first ``steps`` steps
    (the first step discarded)."""
    from ... import scenarios
    from ...closed_loop import simulate
    from .planner import MPPIPlanner

    sc = scenarios.get(experiment).with_(time_limit_s=(steps + 1) * sc_ts(experiment))
    tau = simulate(sc, MPPIPlanner(cfg), seed=seed).steps["tau_a_s"].dropna().to_numpy()[1:]
    return float(np.mean(tau))


def sc_ts(experiment: str) -> float:
    from ... import scenarios

    return float(scenarios.get(experiment).problem.ts)


def nn_step_cost(experiment: str, steps: int | None = None, seed: int = 0,
                 n: int | None = None) -> tuple[float, int]:
    """The NN sampler's mean tau_a at the committed default (paper hyperparameters; ``n``
    candidates if given) over a whole mission of ``experiment`` (or its first ``steps`` control
    steps), the first step (with the kernel compile) discarded: ``(tau_a, steps timed)``.  The
    whole mission, because the NN's cost per step changes along it (every candidate runs the
    full horizon until one reaches the goal in prediction)."""
    from ... import scenarios
    from ...closed_loop import simulate
    from ...sampler import PlannerConfig

    sc = scenarios.get(experiment)
    cfg = PlannerConfig() if n is None else PlannerConfig(n=n)
    if sc.layers is not None:
        cfg = cfg.with_(layers=tuple(sc.layers))
    if sc.tolerances is not None:
        cfg = cfg.with_(tolerances=sc.tolerances)
    if steps is not None:
        sc = sc.with_(time_limit_s=(steps + 1) * sc_ts(experiment))
    tau = simulate(sc, cfg, seed=seed).steps["tau_a_s"].dropna().to_numpy()[1:]
    return float(np.mean(tau)), len(tau)


def calibrate_tuned(root: Path, experiments=EXPERIMENTS, quick: bool = False):
    """Measure, per experiment, the NN sampler's tau_a (a whole mission, seed 0) and the tuned
    MPPI's step cost at :data:`CALIBRATION_KS` (fitted as ``a + b K``), then the budgets:
    equal-time's K is the largest multiple of 32 whose fitted cost is at most the NN's tau_a;
    equal-steps is one work ``K H`` for every experiment, the largest of
    :data:`EQUAL_STEPS_LADDER` whose estimated protocol half (10 seeds, the steps per run of the
    picked setting's tuning runs) fits :data:`PROTOCOL_HALF_S`.  Writes
    ``root/tuning/calibration.csv`` and ``budgets.csv``."""
    import os

    import pandas as pd

    from ... import scenarios
    from ...runtime import current, init

    if current() is None:
        init(arch="cpu")
    Ks = (32, 64) if quick else CALIBRATION_KS
    steps = 3 if quick else CALIBRATION_STEPS
    rows, budgets = [], []
    tr_dir = Path(root) / "tuning"
    load = os.getloadavg()[0]
    for name in experiments:
        nn, nn_steps = nn_step_cost(name, steps if quick else None, n=512 if quick else None)
        rows.append(dict(experiment=name, planner="nn", K=np.nan, horizon=200, tau_a_mean_s=nn,
                         steps=nn_steps, load_1min=load))
        taus = []
        for K in Ks:
            t = step_cost(name, tuned_config(name, K, "calibration", root), steps)
            taus.append(t)
            rows.append(dict(experiment=name, planner="mppi", K=K,
                             horizon=tuned_settings(name, root)["horizon"], tau_a_mean_s=t,
                             steps=steps, load_1min=os.getloadavg()[0]))
        b, a = np.polyfit(np.asarray(Ks, float), np.asarray(taus), 1)
        K_eq = int(max(32, ((nn - a) / b) // 32 * 32)) if b > 0 else int(Ks[-1])
        s = tuned_settings(name, root)
        from .autotuning import SHARED

        path = tr_dir / f"trace_{name}.csv"
        if not path.exists() and name in SHARED:  # tuned on the other experiment
            path = tr_dir / f"trace_{SHARED[name]}.csv"
        tr = pd.read_csv(path) if path.exists() else pd.DataFrame(columns=["steps", *s])
        pick = np.ones(len(tr), bool)
        for f in ("variant", "horizon", "lambda_", "sigma_rate", "sigma_a1"):
            pick &= tr[f].astype(str).to_numpy() == str(s[f])
        # steps per run: the picked setting's tuning runs (else the scenario's time limit)
        est_steps = float(tr.loc[pick, "steps"].mean()) if pick.any() else \
            float(scenarios.get(name).problem.max_steps)
        budgets.append(dict(experiment=name, horizon=s["horizon"], variant=s["variant"],
                            nn_tau_a_s=nn, fit_a_s=a, fit_b_s=b, equal_time_K=K_eq,
                            est_steps_per_run=est_steps))
    cal = pd.DataFrame(rows)
    bud = pd.DataFrame(budgets)
    work = EQUAL_STEPS_LADDER[0]
    for w in EQUAL_STEPS_LADDER:
        est = sum(10 * r.est_steps_per_run * (r.fit_a_s + r.fit_b_s * w / r.horizon)
                  for r in bud.itertuples())
        if est <= PROTOCOL_HALF_S:
            work = w
    bud["equal_steps_work"] = work
    bud["equal_steps_K"] = [max(32, int(round(work / h / 32)) * 32) for h in bud["horizon"]]
    if quick:
        bud["equal_time_K"] = QUICK_K // 8
        bud["equal_steps_K"] = QUICK_K // 4
    tr_dir.mkdir(parents=True, exist_ok=True)
    cal.to_csv(tr_dir / "calibration.csv", index=False)
    bud.to_csv(tr_dir / "budgets.csv", index=False)
    return bud


def tuned_budget_K(experiment: str, budget: str, root: Path | None = None) -> int:
    """K of the tuned peer at ``budget`` on ``experiment`` (``root/tuning/budgets.csv``)."""
    import pandas as pd

    from ...paths import REPO

    if budget not in BUDGETS:
        raise ValueError(f"budget must be one of {BUDGETS}, got {budget!r}")
    path = Path(root or REPO / "data" / "mppi") / "tuning" / "budgets.csv"
    if not path.exists():
        raise ValueError(f"no MPPI budgets at {path}: run python -m nnsample mppi calibrate")
    b = pd.read_csv(path).set_index("experiment")
    if experiment not in b.index:
        raise ValueError(f"{path} has no budget for experiment={experiment!r}")
    return int(b.loc[experiment, budget.replace("-", "_") + "_K"])


def run_protocol(root: Path, experiments=EXPERIMENTS, seeds: int = 10, quick: bool = False,
                 time_limit_s: float | None = None) -> None:
    """Every experiment at both budgets with its tuned settings into ``root/<budget>/<exp>``
    (resumable per seed, tqdm): equal-time first, then equal-steps."""
    from ... import runner

    for budget in ("equal-time", "equal-steps"):
        for name in experiments:
            cfg = tuned_config(name, tuned_budget_K(name, budget, root), budget, root)
            runner.run_experiment(name, seeds=2 if quick else seeds, quick=quick, planner="mppi",
                                  config=cfg, out=Path(root) / budget,
                                  time_limit_s=2.0 if quick else time_limit_s)
