"""CommonRoad goals read the way CommonRoad means them (nnsample.world.commonroad_goal): the
waypoint at the near edge of a far region along the route, wide velocity and orientation
intervals given whole, a standstill goal braked to v = 0 inside the region by the closed loop,
and bad goals refused naming the field.  Scenes built here with commonroad-io's API (a straight
road), and two real ones from commonroad-io (data/commonroad/benchmark/MANIFEST.csv)."""

import math

import numpy as np
import pytest

pytest.importorskip("commonroad")
pytest.importorskip("commonroad_dc")
pytest.importorskip("commonroad_route_planner")
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

import shapely  # noqa: E402
from commonroad.common.file_writer import CommonRoadFileWriter, OverwriteExistingFile  # noqa: E402
from commonroad.common.util import AngleInterval, Interval  # noqa: E402
from commonroad.geometry.shape import Rectangle, ShapeGroup  # noqa: E402
from commonroad.planning.goal import GoalRegion  # noqa: E402
from commonroad.planning.planning_problem import PlanningProblem, PlanningProblemSet  # noqa: E402
from commonroad.scenario.lanelet import Lanelet, LaneletNetwork, LaneletType  # noqa: E402
from commonroad.scenario.scenario import Scenario as CRScenario  # noqa: E402
from commonroad.scenario.state import CustomState, InitialState  # noqa: E402

import nnsample as ns  # noqa: E402
from nnsample.common.paths import REPO  # noqa: E402
from nnsample.experiments import closed_loop  # noqa: E402
from nnsample.experiments.commonroad_benchmark import NN_PINNED  # noqa: E402
from nnsample.planning.contract import Report  # noqa: E402
from nnsample.world import commonroad_goal as cg  # noqa: E402
from nnsample.world import verify  # noqa: E402
from nnsample.world.commonroad import from_commonroad  # noqa: E402
from nnsample.world.features import Tolerances, deviations, within_tolerance  # noqa: E402

DATA = REPO / "data" / "commonroad" / "benchmark"  # the benchmark's copies (MANIFEST.csv: source, licence)
LANE_W = 3.5
PATH_STEP = cg.PATH_STEP_M


def _road(length=300.0, lanes=2):
    """A straight road along +x from x = -20: ``lanes`` lanes of 3.5 m, lane k centred at
    y = 3.5 k (lanelet ids 1, 2, ...), adjacent in the same direction."""
    out = []
    x = np.linspace(-20.0, length, 65)
    for k in range(lanes):
        yc = LANE_W * k
        mk = lambda y: np.column_stack([x, np.full_like(x, y)])  # noqa: E731
        out.append(Lanelet(mk(yc + LANE_W / 2), mk(yc), mk(yc - LANE_W / 2), k + 1,
                           adjacent_left=k + 2 if k + 1 < lanes else None,
                           adjacent_left_same_direction=True if k + 1 < lanes else None,
                           adjacent_right=k if k > 0 else None,
                           adjacent_right_same_direction=True if k > 0 else None,
                           lanelet_type={LaneletType.URBAN}))
    return LaneletNetwork.create_from_lanelet_list(out)


def _scene(tmp_path, name, start, goal_state, lanelets_of_goal=None, lanes=2):
    """A CommonRoad file (format 2020a, written by commonroad-io) with the straight road, no
    obstacle, and one planning problem from ``start`` [x, y, phi, v] to ``goal_state``."""
    sc = CRScenario(dt=0.1)
    sc.add_objects(_road(lanes=lanes))
    init = InitialState(position=np.array(start[:2], float), orientation=float(start[2]),
                        velocity=float(start[3]), time_step=0, yaw_rate=0.0, slip_angle=0.0)
    goal = GoalRegion([goal_state], lanelets_of_goal_position=lanelets_of_goal)
    pps = PlanningProblemSet([PlanningProblem(1, init, goal)])
    out = tmp_path / f"{name}.xml"
    CommonRoadFileWriter(sc, pps, "nnsample tests", "-", "-", set(),
                         decimal_precision=12).write_to_file(str(out), OverwriteExistingFile.ALWAYS)
    return out


def _far_group(tmp_path):
    """The issue's first case: a shape group in lane 1 from 53 m to 101 m ahead (two rectangles
    meeting at 77 m, its centre), a 4 s window, the start at 12 m/s.  Its centre cannot be
    reached in time at 12 +- 1.39 m/s (at most 68 m in 4 s, speeding up and slowing down
    again), and the car does not enter the group on its way there at about 12 m/s (48 m in 4
    s); its near edge can be reached."""
    rects = [Rectangle(24.0, 3.0, np.array([x, 0.0]), 0.0) for x in (65.0, 89.0)]
    gs = CustomState(time_step=Interval(0, 40), position=ShapeGroup(rects))
    return _scene(tmp_path, "far_group", [0.0, 0.0, 0.0, 12.0], gs)


def _wide_velocity(tmp_path):
    """A goal 50 m ahead of a standing start, 20 m long, with a wide velocity interval
    [0, 50] m/s (middle 25 m/s: out of reach within 50 m from rest) and a narrow orientation
    interval +-0.01 rad (the issue's second case)."""
    gs = CustomState(time_step=Interval(0, 150), position=Rectangle(20.0, 3.0, np.array([60.0, 0.0]), 0.0),
                     velocity=Interval(0.0, 50.0), orientation=AngleInterval(-0.01, 0.01))
    return _scene(tmp_path, "wide_velocity", [0.0, 0.0, 0.0, 0.0], gs)


def _parking(tmp_path, width=0.15):
    """A parking-bay goal on the lane: a rectangle 6 m long and ``width`` wide (the issue's 0.15
    m) 20 m ahead, velocity [0, 0], orientation +-0.1 rad, from 5 m/s."""
    gs = CustomState(time_step=Interval(0, 150), position=Rectangle(6.0, width, np.array([25.0, 0.0]), 0.0),
                     velocity=Interval(0.0, 0.0), orientation=AngleInterval(-0.1, 0.1))
    return _scene(tmp_path, "parking", [0.0, 0.0, 0.0, 5.0], gs)


def _box_points(wp, tol, n=4000, seed=0):
    """Random states the planner's tolerance test accepts at ``wp`` (headings within phi)."""
    rng = np.random.default_rng(seed)
    h = wp[2] + rng.uniform(-tol.phi, tol.phi, n)
    xi, eta = rng.uniform(-tol.xi, tol.xi, n), rng.uniform(-tol.eta, tol.eta, n)
    x = wp[0] + np.cos(h) * xi - np.sin(h) * eta
    y = wp[1] + np.sin(h) * xi + np.cos(h) * eta
    z = np.column_stack([x, y, h, np.full(n, wp[3])])
    assert within_tolerance(deviations(z, wp), tol).all()
    return z


def _hull_at(wp, tol):
    """The box set's hull (every position the planner's test accepts) placed at ``wp``."""
    loc = cg.box_set(tol.xi, tol.eta, tol.phi)
    c, s = math.cos(wp[2]), math.sin(wp[2])
    return shapely.Polygon(np.column_stack([wp[0] + c * loc[:, 0] - s * loc[:, 1],
                                            wp[1] + s * loc[:, 0] + c * loc[:, 1]]))


def _hull_fits(sc, wp, tol):
    members = cg.members_of(sc.world.problem.goal.state_list[0].position)
    return any(g.contains(_hull_at(wp, tol)) for g in members)


def _position_holds(sc, z):
    goal = sc.world.problem.goal.state_list[0]
    return all(goal.position.contains_point(np.array(p[:2])) for p in z)


# ----------------------------------------------------------------------------- the mapping
def test_far_shape_group_waypoint_on_the_near_edge(tmp_path):
    sc = from_commonroad(_far_group(tmp_path))
    wp, tol = sc.mission.waypoints[0], sc.problem.tolerances
    # the near edge (53 m) plus the box set's half-length (about 1.03 m) and the 1 cm inset
    assert 54.0 < wp[0] < 54.2 and wp[1] == pytest.approx(0.0, abs=1e-9)
    assert wp[2] == pytest.approx(0.0, abs=1e-9)  # no goal orientation: the route's heading
    assert wp[3] == 12.0 and tol == Tolerances()  # no velocity: the start's speed, paper's tols
    assert not sc.standstill
    assert _position_holds(sc, _box_points(wp, tol))  # reaching the box meets is_reached's test
    assert "route planner" not in sc.description  # the route planner found the route


def test_waypoint_not_behind_a_start_inside_the_region(tmp_path):
    """Starting inside the lane-long goal (ZAM_Tutorial's lanelet goal), the waypoint is where
    the start is at its speed when the window opens, not at the start."""
    gs = CustomState(time_step=Interval(30, 40), position=Rectangle(300.0, 3.0, np.array([140.0, 0.0]), 0.0))
    sc = from_commonroad(_scene(tmp_path, "inside", [0.0, 0.0, 0.0, 10.0], gs))
    assert sc.mission.waypoints[0][0] == pytest.approx(30.0, abs=PATH_STEP)
    zam = ns.scenarios.get("commonroad:data/commonroad/ZAM_Tutorial-1_1_T-1.xml")
    assert zam.mission.waypoints[0][:2] == pytest.approx([15.0 + 22.0 * 3.5, 0.0], abs=PATH_STEP)


def test_no_route_falls_back_to_the_lanes_followed(tmp_path):
    """A start on no lanelet: the route planner finds no route; the lanes followed from the
    start (here: straight on) stand in, and the notes say so."""
    gs = CustomState(time_step=Interval(0, 50), position=Rectangle(10.0, 3.0, np.array([30.0, -8.0]), 0.0))
    sc = from_commonroad(_scene(tmp_path, "offroad", [0.0, -8.0, 0.0, 5.0], gs))
    assert "no route (commonroad-route-planner: No initial lanelet ids found): the lanes " \
           "followed from the start" in sc.description
    wp = sc.mission.waypoints[0]
    assert 26.0 < wp[0] < 26.2 and wp[1] == pytest.approx(-8.0) and wp[2] == 0.0


def test_wide_intervals_are_given_whole(tmp_path):
    sc = from_commonroad(_wide_velocity(tmp_path))
    wp, tol = sc.mission.waypoints[0], sc.problem.tolerances
    assert wp[3] == 25.0 and tol.v == 25.0  # the whole [0, 50]
    assert wp[2] == pytest.approx(0.0, abs=1e-12) and tol.phi == pytest.approx(0.01)
    assert 50.9 < wp[0] < 51.2  # the near edge (50 m) and the box set's half-length
    assert _position_holds(sc, _box_points(wp, tol))
    # a wide orientation interval: its middle and half-width (ZAM_Tutorial: [-1.0491, 0.95091])
    zam = ns.scenarios.get("commonroad:data/commonroad/ZAM_Tutorial-1_1_T-1.xml")
    assert zam.problem.tolerances.phi == pytest.approx(1.000005)
    assert _position_holds(zam, _box_points(zam.mission.waypoints[0], zam.problem.tolerances))


def test_standstill_goal_maps_to_a_stop(tmp_path):
    sc = from_commonroad(_parking(tmp_path))
    wp, tol = sc.mission.waypoints[0], sc.problem.tolerances
    assert sc.standstill and sc.problem.standstill
    assert wp[3] == 0.0 and tol.v == Tolerances().v  # approach slowly
    # the 0.15 m wide rectangle: the box shrinks to fit (eta <= 0.065 m inside the 1 cm inset)
    assert tol.eta < 0.065 and tol.xi / tol.eta == pytest.approx(4.0)
    assert _position_holds(sc, _box_points(wp, tol))
    assert "standstill" in sc.description


@pytest.mark.parametrize("phi", [0.005, math.radians(10), 1.0, math.pi])
def test_box_set_holds_every_accepted_position(phi):
    tol = Tolerances(phi=phi)
    hull = _hull_at(np.zeros(4), tol)
    z = _box_points(np.zeros(4), tol, n=20000)
    assert shapely.contains_xy(hull, z[:, 0], z[:, 1]).all()
    # and not much more: the union of the box at 721 headings
    union = shapely.union_all([_hull_at(np.array([0.0, 0.0, h, 0.0]), Tolerances(phi=1e-9))
                               for h in np.linspace(-phi, phi, 721)])
    assert hull.area < 1.3 * union.area


# ----------------------------------------------------------------------------- bad input
def test_bad_goals_name_the_field(tmp_path):
    gs = CustomState(time_step=Interval(0, 50), position=Rectangle(6.0, 3.0, np.array([25.0, 0.0]), 0.0),
                     orientation=AngleInterval(0.2, 0.2))
    with pytest.raises(ValueError, match=r"<goalState> <orientation>: the interval \[0.2, 0.2\] "
                                         "has zero width"):
        from_commonroad(_scene(tmp_path, "zero_phi", [0.0, 0.0, 0.0, 5.0], gs))
    gs = CustomState(time_step=Interval(0, 50), position=Rectangle(6.0, 3.0, np.array([25.0, 0.0]), 0.0),
                     velocity=Interval(5.0, 5.0))
    with pytest.raises(ValueError, match=r"<goalState> <velocity>: the interval \[5, 5\] has zero "
                                         r"width.*\[0, 0\]"):
        from_commonroad(_scene(tmp_path, "zero_v", [0.0, 0.0, 0.0, 5.0], gs))
    with pytest.raises(ValueError, match=r"<goalState> <position>: the goal position has no "
                                         r"interior"):
        from_commonroad(_parking(tmp_path, width=0.015))
    with pytest.raises(ValueError, match="Scenario.standstill must be a bool"):
        ns.scenarios.get("exp2-nn522").with_(standstill="yes")
    with pytest.raises(ValueError, match="Scenario.standstill=True needs a world"):
        ns.scenarios.get("exp2-nn522").with_(standstill=True)


# ----------------------------------------------------------------------------- the closed loop
class _Cruise:
    """An online planner that holds its speed and drives straight (no NN: the loop's rule)."""

    name, config = "cruise", None

    def reset(self, problem, vehicle, seed):
        self.vp = vehicle

    def act(self, obs):
        vp = self.vp
        return (np.array([0.0, vp.a_idle]), Report(False, False, "free", 0.0, 1))


def test_closed_loop_brakes_to_standstill_inside_the_region(tmp_path):
    sc = from_commonroad(_parking(tmp_path))
    r = closed_loop.simulate(sc, _Cruise(), seed=0)
    st = r.steps
    brake = st["plan_status"] == "standstill"
    assert r.success and brake.any()
    first = int(np.flatnonzero(brake)[0])
    assert brake.iloc[first:-1].all() and not brake.iloc[:first].any()  # from then on
    assert st["tau_a_s"][brake].isna().all()
    assert st["v"].iloc[-1] == 0.0 and st["v"].iloc[-2] > 0.0  # lands exactly on 0
    z = st[["x", "y", "phi", "v"]].to_numpy()
    assert sc.world.goal_reached(z[-1], st["t"].iloc[-1])
    assert not any(sc.world.goal_reached(q, t) for q, t in zip(z[:-1], st["t"].iloc[:-1], strict=True))
    # braking at the vehicle's limit (the last step less), the model followed
    dv = np.diff(st["v"].to_numpy())[first:]
    assert np.allclose(dv[:-1], sc.vehicle.uv_min * sc.ts) and sc.vehicle.uv_min * sc.ts <= dv[-1] < 0
    ok, _clear, problems = verify.verify_steps(sc, st, claimed_success=True)
    assert ok and problems == []


def test_without_standstill_the_loop_never_brakes(tmp_path):
    sc = from_commonroad(_parking(tmp_path)).with_(standstill=False)
    r = closed_loop.simulate(sc.with_(time_limit_s=3.0), _Cruise(), seed=0)
    assert not r.success and (r.steps["plan_status"] != "standstill").all()


@pytest.mark.parametrize("make, n", [(_far_group, 512), (_wide_velocity, 2048), (_parking, 2048)])
def test_quick_runs_reach_the_goal(tmp_path, ti_cpu, make, n):
    # the NN sampler as the CommonRoad benchmark runs it (kappa = 1/s, NN_PINNED); with today's
    # 2/s the far group's tight 4 s window is met in 1 of seeds 0-2 at n = 512 (kappa = 1/s: 2 of
    # 3; docs/commonroad.md)
    sc = from_commonroad(make(tmp_path))
    r = ns.simulate(sc, ns.PlannerConfig(n=n, **dict(NN_PINNED)), seed=0)
    assert r.success, (r.reason, r.steps.iloc[-1].to_dict())
    z = r.steps[["x", "y", "phi", "v"]].to_numpy()
    assert sc.world.goal_reached(z[-1], r.steps["t"].iloc[-1])
    if sc.standstill:
        assert z[-1, 3] == 0.0 and (r.steps["plan_status"] == "standstill").any()
    ok, _clear, problems = verify.verify_steps(sc, r.steps, claimed_success=True)
    assert ok, problems


# ----------------------------------------------------------------------------- real scenes
def test_loading_bay_standstill_goal_plans():
    """commonroad-io's ZAM_Loading_Bay-1_1_T, problem 100: goal velocity [0, 0], a 13 m x 0.15 m
    rectangle in a bay off the lanes, orientation +-0.005 rad (refused before)."""
    sc = from_commonroad(DATA / "ZAM_Loading_Bay-1_1_T.xml", 100)
    wp, tol = sc.mission.waypoints[0], sc.problem.tolerances
    assert sc.standstill and wp[3] == 0.0 and tol.phi == pytest.approx(0.005)
    assert "does not pass through the goal region" in sc.description  # the bay is off the route
    assert _position_holds(sc, _box_points(wp, tol))
    r = closed_loop.simulate(sc.with_(time_limit_s=0.3), _Cruise(), seed=0)
    assert len(r.steps) == 4 and (r.steps["plan_status"].iloc[:-1] == "free").all()


def test_loading_bay_nn_plans(ti_cpu):
    """The NN sampler plans the bay's first steps (the bay itself lies off the lanelets: the
    road's boundary points stand between it and the goal, so it is not reached here)."""
    sc = from_commonroad(DATA / "ZAM_Loading_Bay-1_1_T.xml", 100).with_(time_limit_s=0.5)
    r = ns.simulate(sc, ns.PlannerConfig(n=512), seed=0)
    assert len(r.steps) == 6 and r.steps["plan_status"].iloc[:-1].isin(["reached", "free"]).all()


def test_peach_lanelet_group_goal_on_the_route():
    """commonroad-io's USA_Peach-4_8_T-1, problem 603: a goal of four lanelets (a shape group):
    the waypoint is on the route, inside one member, with the paper's box."""
    sc = from_commonroad(DATA / "USA_Peach-4_8_T-1.xml", 603)
    wp, tol = sc.mission.waypoints[0], sc.problem.tolerances
    goal = sc.world.problem.goal.state_list[0]
    assert type(goal.position).__name__ == "ShapeGroup" and len(goal.position.shapes) == 4
    assert tol == Tolerances()
    assert _position_holds(sc, _box_points(wp, tol))
    assert _hull_fits(sc, wp, tol)
    # no goal orientation: the route's direction at the waypoint (a curve here)
    path = cg.route_path(sc.world.cr, sc.world.problem)
    k = int(np.argmin(np.hypot(*(path[:-1] - wp[:2]).T)))
    k = k if k + 1 < len(path) else k - 1
    e = path[k + 1] - path[k]
    assert abs(math.remainder(wp[2] - math.atan2(e[1], e[0]), 2 * math.pi)) < 0.05
    # the nearest such point: 0.5 m back along the route, the box no longer fits
    back = wp[:2] - 0.5 * np.array([math.cos(wp[2]), math.sin(wp[2])])
    assert not _hull_fits(sc, np.r_[back, wp[2:]], tol)
