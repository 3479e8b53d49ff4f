"""The paper's figures, drawn from our results (and the paper's own curves where it gives them).

Every notebook cell that draws calls one of these functions; every figure is saved with
:func:`savefig` (PDF and PNG, byte-stable: no timestamps, no software tag, fixed dpi).  The
functions live in one module per chapter and are all re-exported here (``plotting.fn(...)``):

* :mod:`.core` -- :func:`savefig`, the style, the shared drawing helpers and :func:`mission_panel`
  (start, numbered waypoints, auxiliary waypoints unnumbered: :func:`waypoint_labels`);
* :mod:`.overview` -- notebook 00: :func:`closed_loop_diagram` (the paper's Fig. 1) and
  :func:`snapshot_figure` (one control step, recorded by
  :func:`nnsample.experiments.closed_loop.snapshot`);
* :mod:`.features` -- notebook 02: :func:`frame_figure` (a replica of the paper's Fig. 2: the
  world and EV-aligned frames, a goal setpoint's deviations, the obstacle points, the range
  field :func:`range_field`);
* :mod:`.tshc` -- notebook 04: :func:`tshc_batch_figure`, :func:`tshc_restarts_figure`;
* :mod:`.collision` -- notebook 03: :func:`halfplane_panel`, :func:`swept_panel`;
* :mod:`.experiments` -- notebooks 05-09 (and 01): :func:`planar_grid`, :func:`overlay`,
  :func:`states_panel`, :func:`controls_panel`, :func:`experiment_figure`, :func:`trend_figure`,
  :func:`unwrap_deg`, :func:`wrap_deg`;
* :mod:`.baselines` -- notebooks 10 and 13: :func:`rrt_paths_figure`,
  :func:`rrt_kinodynamic_figure`, :func:`mppi_tuning_figure`, :func:`trajectories_figure`;
* :mod:`.comparison` -- notebooks 05-09, 11 and 17: :func:`compare` (ours beside the numbers the
  paper prints, :data:`nnsample.studies.paper.PAPER`), :func:`seed_statistics_figure`,
  :func:`rates_figure`;
* :mod:`.performance` -- notebook 12: :func:`tau_comparison`, :func:`scaling_figure`;
* :mod:`.primitives` -- notebook 14: :func:`primitive_tasks_figure`,
  :func:`primitive_training_figure`, :func:`primitive_sweep_figure`;
* :mod:`.waypoints` -- notebook 15: :func:`waypoint_selection_figure`;
* :mod:`.commonroad` -- notebook 16: :func:`commonroad_figure`, :func:`point_counts_figure`;
* :mod:`.benchmark` -- notebook 19: :func:`outcomes_figure`, :func:`costs_figure`,
  :func:`clearance_figure`.
"""

from __future__ import annotations

from nnsample.experiments.closed_loop import Snapshot
from nnsample.plotting.baselines import (
    MPPI_BUDGET_STYLES,
    mppi_tuning_figure,
    rrt_kinodynamic_figure,
    rrt_paths_figure,
    trajectories_figure,
)
from nnsample.plotting.benchmark import clearance_figure, costs_figure, outcomes_figure
from nnsample.plotting.collision import halfplane_panel, swept_panel
from nnsample.plotting.commonroad import CR_STYLES, commonroad_figure, point_counts_figure
from nnsample.plotting.comparison import COUNT_KEYS, compare, rates_figure, seed_statistics_figure
from nnsample.plotting.core import (
    AUX_COLOR,
    DPI,
    EV_CMAP,
    OBST_CMAP,
    OURS_STYLE,
    PAPER_STYLE,
    draw_chassis,
    label_outer_xy,
    metre_ticks,
    mission_panel,
    moving_obstacles,
    obstacle_box,
    plt_figure,
    savefig,
    waypoint_labels,
)
from nnsample.plotting.experiments import (
    controls_panel,
    experiment_figure,
    overlay,
    planar_grid,
    states_panel,
    trend_figure,
    unwrap_deg,
    wrap_deg,
)
from nnsample.plotting.features import frame_figure, range_field
from nnsample.plotting.overview import closed_loop_diagram, snapshot_figure
from nnsample.plotting.performance import scaling_figure, tau_comparison
from nnsample.plotting.primitives import (
    primitive_sweep_figure,
    primitive_tasks_figure,
    primitive_training_figure,
)
from nnsample.plotting.tshc import tshc_batch_figure, tshc_restarts_figure
from nnsample.plotting.waypoints import SETPOINT_COLORS, waypoint_selection_figure
from nnsample.studies.paper import MACHINE as PAPER_MACHINE

__all__ = [
    "tshc_batch_figure", "tshc_restarts_figure",
    # core
    "AUX_COLOR", "DPI", "EV_CMAP", "OBST_CMAP", "OURS_STYLE", "PAPER_MACHINE", "PAPER_STYLE",
    "draw_chassis", "label_outer_xy", "metre_ticks", "mission_panel", "moving_obstacles",
    "obstacle_box", "plt_figure", "savefig", "waypoint_labels",
    # notebook 00
    "Snapshot", "closed_loop_diagram", "snapshot_figure",
    # notebook 02
    "frame_figure", "range_field",
    # notebook 03
    "halfplane_panel", "swept_panel",
    # notebooks 01, 05-09
    "controls_panel", "experiment_figure", "overlay", "planar_grid", "states_panel", "trend_figure",
    "unwrap_deg", "wrap_deg",
    # notebooks 10, 13
    "MPPI_BUDGET_STYLES", "mppi_tuning_figure", "rrt_kinodynamic_figure", "rrt_paths_figure",
    "trajectories_figure",
    # notebooks 05-09, 11, 17
    "COUNT_KEYS", "compare", "rates_figure", "seed_statistics_figure",
    # notebook 12
    "scaling_figure", "tau_comparison",
    # notebook 14
    "primitive_sweep_figure", "primitive_tasks_figure", "primitive_training_figure",
    # notebook 15
    "SETPOINT_COLORS", "waypoint_selection_figure",
    # notebook 16
    "CR_STYLES", "commonroad_figure", "point_counts_figure",
    # notebook 19
    "clearance_figure", "costs_figure", "outcomes_figure",
]
