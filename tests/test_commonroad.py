"""CommonRoad scenes: the loader on the shipped files (and after commonroad-io writes them again),
clear errors, time-varying perception, CommonRoad's goal test, and the drivability-checker
verifier on runs that collide, leave the road, or are clean."""

import math
import re

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("commonroad")
pytest.importorskip("commonroad_dc")
# commonroad-io's generated protobuf modules warn on import; nothing of ours
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

import shapely  # noqa: E402
from commonroad.common.file_reader import CommonRoadFileReader  # noqa: E402
from commonroad.common.file_writer import CommonRoadFileWriter, OverwriteExistingFile  # noqa: E402

import nnsample as ns  # noqa: E402
from nnsample.common.paths import REPO  # noqa: E402
from nnsample.experiments import closed_loop  # noqa: E402
from nnsample.world import verify  # noqa: E402
from nnsample.world.commonroad import CommonRoadPerception, from_commonroad  # noqa: E402
from nnsample.world.model import step  # noqa: E402

DATA = REPO / "data" / "commonroad"
FILES = ["ZAM_Tutorial-1_1_T-1.xml", "ZAM_Tutorial-1_2_T-1.xml", "FRA_Anglet-1_1_T-1.xml"]


@pytest.fixture(scope="module")
def scenes():
    return {f: ns.scenarios.get(f"commonroad:data/commonroad/{f}") for f in FILES}


def _cr(f):
    return CommonRoadFileReader(str(DATA / f)).open()


@pytest.mark.parametrize("f", FILES)
def test_loader_matches_commonroad_io(scenes, f):
    sc = scenes[f]
    cr, pps = _cr(f)
    pp = next(iter(pps.planning_problem_dict.values()))
    ist = pp.initial_state
    assert sc.name == "commonroad-" + f[:-4]
    assert np.array_equal(sc.mission.start, [*ist.position, ist.orientation, ist.velocity])
    goal = pp.goal.state_list[0]
    assert sc.time_limit_s == pytest.approx((goal.time_step.end - ist.time_step) * cr.dt)
    wp = sc.mission.waypoints[0]
    # the waypoint, at a time inside the goal's interval, passes CommonRoad's own test
    t_in = (goal.time_step.start - ist.time_step) * cr.dt
    assert sc.world.goal_reached(wp, t_in)
    assert not sc.world.goal_reached(wp, t_in - cr.dt)
    if goal.has_value("position"):  # on the route (the lane), where the start is at its speed
        # when the window opens: the start is already in the lanelet goal (commonroad_goal)
        assert wp[:2] == pytest.approx([ist.position[0] + ist.velocity * t_in, ist.position[1]],
                                       abs=0.05)
    if goal.has_value("orientation"):
        assert wp[2] == pytest.approx(0.5 * (goal.orientation.start + goal.orientation.end))
    if not goal.has_value("velocity"):
        assert wp[3] == ist.velocity  # the documented stand-in: the initial speed
    # every obstacle's points lie on its real shape's boundary, at most `spacing` apart, with the
    # obstacle's heading and speed at that time
    sp = sc.world.perception.spacing
    for t in (0.0, 1.0, 2.3):
        k = round(t / cr.dt)
        for o in sc.world.obstacles:
            pts = o.points_at(float(ist.time_step + k))
            shape = o.cr.occupancy_at_time(k).shape
            d = shapely.distance(shape.shapely_object.boundary, shapely.points(pts[:, :2]))
            assert np.max(d) < 1e-9
            gaps = np.hypot(*np.diff(np.vstack([pts[:, :2], pts[:1, :2]]), axis=0).T)
            assert np.max(gaps) <= sp + 1e-9
            state = o.cr.initial_state if not o.dynamic or k == 0 else \
                o.cr.prediction.trajectory.state_at_time_step(k)
            assert np.all(pts[:, 2] == pts[0, 2]) and np.all(pts[:, 3] == pts[0, 3])
            assert math.cos(pts[0, 2] - state.orientation) == pytest.approx(1.0)
            assert pts[0, 3] == pytest.approx(state.velocity if o.dynamic else 0.0)
    # road points: on the road's edge, within the range, spaced under the chassis width
    z = sc.mission.start
    road = sc.world.road_points(z)
    assert len(road) and np.all(np.hypot(road[:, 0] - z[0], road[:, 1] - z[1])
                                <= sc.world.perception.road_range)
    assert np.max(shapely.distance(sc.world.road.boundary, shapely.points(road[:, :2]))) < 1e-6
    assert np.all(road[:, 3] == 0.0)
    assert len(sc.perceive(z, 0.0)) == len(sc.world.points(0.0)) + len(road)


@pytest.mark.parametrize("f", FILES)
def test_round_trip_through_commonroad_writer(scenes, f, tmp_path):
    """Written again by commonroad-io (12 decimals) and read back, the file gives the same
    scenario."""
    cr, pps = _cr(f)
    out = tmp_path / f
    CommonRoadFileWriter(cr, pps, "test", "test", "test", set(), decimal_precision=12).write_to_file(
        str(out), OverwriteExistingFile.ALWAYS)
    a, b = scenes[f], from_commonroad(out)
    assert np.array_equal(a.mission.start, b.mission.start)
    assert np.allclose(a.mission.waypoints, b.mission.waypoints, atol=1e-9)
    assert a.time_limit_s == b.time_limit_s and a.tolerances == b.tolerances
    for t in (0.0, 0.7, 3.0):
        assert np.allclose(a.perceive(a.mission.start, t), b.perceive(b.mission.start, t), atol=1e-9)


def test_dynamic_obstacles_move_along_their_recorded_states(scenes):
    sc = scenes["ZAM_Tutorial-1_2_T-1.xml"]
    cr, _ = _cr("ZAM_Tutorial-1_2_T-1.xml")
    car = cr.obstacle_by_id(42)
    n = len(sc.world.obstacles[1].local)
    for k in (0, 10, 25, 40):
        pts = sc.perceive(sc.mission.start, k * 0.1)
        mine = [o for o in sc.world.obstacles if o.obstacle_id == 42][0].points_at(float(k))
        assert any(np.allclose(pts[i:i + n], mine) for i in range(0, len(pts) - n + 1))
        st = car.initial_state if k == 0 else car.prediction.trajectory.state_at_time_step(k)
        assert mine[:, :2].mean(axis=0) == pytest.approx(st.position, abs=1e-9)  # symmetric
    # the static obstacle stays, the dynamic ones end with their trajectories (CommonRoad's
    # occupancy): after the last step only the static car's points are left
    assert len(sc.world.points(4.1)) == len(sc.world.obstacles[0].local)


def test_resampling_when_dt_differs(tmp_path):
    """dt = 0.2 s: the control steps fall between the recorded steps and are interpolated; the
    goal's steps are the scenario's (the time limit doubles)."""
    cr, pps = _cr("ZAM_Tutorial-1_1_T-1.xml")
    cr.dt = 0.2
    out = tmp_path / "dt02.xml"
    CommonRoadFileWriter(cr, pps, "t", "t", "t", set(), decimal_precision=12).write_to_file(
        str(out), OverwriteExistingFile.ALWAYS)
    sc = from_commonroad(out)
    assert sc.time_limit_s == pytest.approx(8.0)
    o = sc.world.obstacles[0]
    mid = o.points_at(0.5)
    assert mid[:, :2].mean(axis=0) == pytest.approx(0.5 * (o.xy[0] + o.xy[1]), abs=1e-9)
    assert np.allclose(sc.world.points(0.1), mid)
    wp = sc.mission.waypoints[0]
    assert sc.world.goal_reached(wp, 7.0) and not sc.world.goal_reached(wp, 6.9)


def test_problem_id_in_the_name_and_spec():
    sc = ns.scenarios.get("commonroad:data/commonroad/ZAM_Tutorial-1_1_T-1.xml:100")
    assert sc.name == "commonroad-ZAM_Tutorial-1_1_T-1-p100"
    assert re.fullmatch(r"[A-Za-z0-9_.-]+", sc.name)


# ----------------------------------------------------------------------------- errors
def _variant(tmp_path, name, edit):
    text = (DATA / "ZAM_Tutorial-1_2_T-1.xml").read_text()
    p = tmp_path / name
    p.write_text(edit(text))
    return p


def test_bad_file_names_the_file(tmp_path):
    p = _variant(tmp_path, "cut.xml", lambda s: s[: len(s) // 2])
    with pytest.raises(ValueError, match=r"cut\.xml: not a well-formed CommonRoad XML file \(.*line"):
        from_commonroad(p)
    p = _variant(tmp_path, "other.xml", lambda s: "<osm><node/></osm>")
    with pytest.raises(ValueError, match=r"other\.xml: the root element is <osm>"):
        from_commonroad(p)
    with pytest.raises(ValueError, match=r"nowhere\.xml.*does not exist"):
        ns.scenarios.get("commonroad:data/commonroad/nowhere.xml")


def test_missing_planning_problem(tmp_path):
    def drop(s):
        i, j = s.index("<planningProblem"), s.index("</planningProblem>") + len("</planningProblem>")
        return s[:i] + s[j:]

    p = _variant(tmp_path, "noproblem.xml", drop)
    with pytest.raises(ValueError, match=r"noproblem\.xml: the file has no planning problem "
                                         r"\(element <planningProblem>\)"):
        from_commonroad(p)
    with pytest.raises(ValueError, match=r'ZAM_Tutorial-1_2_T-1\.xml: no <planningProblem id="7"> '
                                         r"in the file \(it has \[100\]\)"):
        from_commonroad(DATA / "ZAM_Tutorial-1_2_T-1.xml", 7)


def test_unknown_shape_type(tmp_path):
    def ellipse(s):
        i = s.index("<staticObstacle")
        j, k = s.index("<rectangle>", i), s.index("</rectangle>", i) + len("</rectangle>")
        return s[:j] + "<ellipse><a>2</a><b>1</b></ellipse>" + s[k:]

    p = _variant(tmp_path, "ellipse.xml", ellipse)
    with pytest.raises(ValueError, match=r'ellipse\.xml: <staticObstacle id="43"> has an unknown '
                                         r"shape type <ellipse>"):
        from_commonroad(p)


def test_circle_and_shape_group_obstacles(tmp_path):
    def circle_group(s):
        i = s.index("<staticObstacle")
        j, k = s.index("<rectangle>", i), s.index("</rectangle>", i) + len("</rectangle>")
        return s[:j] + ("<circle><radius>1.5</radius><center><x>0</x><y>0</y></center></circle>"
                        "<circle><radius>0.5</radius><center><x>3</x><y>0</y></center></circle>") + s[k:]

    sc = from_commonroad(_variant(tmp_path, "circles.xml", circle_group))
    o = sc.world.obstacles[0]
    pts = o.points_at(0.0)[:, :2]
    occ = o.cr.occupancy_at_time(0).shape
    assert type(occ).__name__ == "ShapeGroup"
    centres = np.array([s.center for s in occ.shapes])
    radii = np.array([s.radius for s in occ.shapes])
    d = np.hypot(pts[:, None, 0] - centres[None, :, 0], pts[:, None, 1] - centres[None, :, 1])
    assert np.min(np.abs(d - radii[None]), axis=1).max() < 1e-9  # on one of the circles
    big = pts[np.hypot(*(pts - [30.0, 3.5]).T) < 2]
    assert np.max(np.hypot(*np.diff(big, axis=0).T)) <= sc.world.perception.spacing


def test_perception_fields_are_checked():
    with pytest.raises(ValueError, match="spacing must be < 2 m"):
        CommonRoadPerception(spacing=2.5)
    with pytest.raises(ValueError, match="road_range"):
        CommonRoadPerception(road_range=0)


# ----------------------------------------------------------------------------- the loop, the verifier
def _drive(sc, z0, n, a=(0.0, None)):
    """Step records of driving ``n`` steps with a constant control (``a1`` None: hold speed)."""
    vp = sc.vehicle
    a1 = 2.0 * (0.0 - vp.uv_min) / (vp.uv_max - vp.uv_min) - 1.0 if a[1] is None else a[1]
    z, rows = np.asarray(z0, float), []
    for k in range(n):
        rows.append(dict(t=k * 0.1, x=z[0], y=z[1], phi=z[2], v=z[3], a0=a[0], a1=a1))
        z = step(z, np.array([a[0], a1]), vp, 0.1)
    rows.append(dict(t=n * 0.1, x=z[0], y=z[1], phi=z[2], v=z[3], a0=np.nan, a1=np.nan))
    return pd.DataFrame(rows)


def test_verifier_on_a_clean_a_colliding_and_an_off_road_run(scenes):
    sc1, sc2 = scenes["ZAM_Tutorial-1_1_T-1.xml"], scenes["ZAM_Tutorial-1_2_T-1.xml"]
    # straight on in lane 1 at 22 m/s: clear of the merging car, in the goal at step 35
    ok, clear, problems = verify.verify_steps(sc1, _drive(sc1, [15, 0, 0, 22], 35),
                                              claimed_success=True)
    assert ok and problems == [] and clear > 0
    # the same, claimed a failure: flagged by CommonRoad's goal test
    _, _, problems = verify.verify_steps(sc1, _drive(sc1, [15, 0, 0, 22], 35), claimed_success=False)
    assert any("GoalRegion.is_reached says True" in p for p in problems)
    # into the parked car of ZAM_Tutorial-1_2 (centred at x = 30 m in lane 2)
    ok, clear, problems = verify.verify_steps(sc2, _drive(sc2, [15, 3.5, 0, 10], 15))
    assert not ok and clear == 0.0
    assert any("collision with obstacle 43" in p for p in problems)
    assert any("drivability checker" in p and "occupancy" in p for p in problems)
    # off the road to the right
    _, _, problems = verify.verify_steps(sc1, _drive(sc1, [15, 0, -0.3, 10], 10))
    assert any("leaves the road" in p for p in problems)


def test_mission_step_without_and_with_a_world(scenes):
    ex = ns.scenarios.get("exp2-nn522")
    tol = ns.PlannerConfig().tolerances
    goal = ex.mission.waypoints[0]
    assert closed_loop.mission_step(ex, goal, 1.0, 0, tol) == (1, True, "all waypoints reached")
    sc = scenes["ZAM_Tutorial-1_1_T-1.xml"]
    wp = sc.mission.waypoints[0]
    assert closed_loop.mission_step(sc, wp, 3.0, 0, tol)[:2] == (0, False)  # before the interval
    wp_, done, why = closed_loop.mission_step(sc, wp, 3.5, 0, tol)
    assert (wp_, done) == (0, True) and "is_reached" in why


def test_quick_closed_loop_ends_by_the_goal_test(scenes, ti_cpu):
    sc = scenes["ZAM_Tutorial-1_1_T-1.xml"]
    r = ns.simulate(sc, ns.PlannerConfig(n=512), seed=0)
    z = r.steps[["x", "y", "phi", "v"]].to_numpy()
    t = r.steps["t"].to_numpy()
    hits = [sc.world.goal_reached(z[k], t[k]) for k in range(1, len(z))]
    assert r.success == any(hits)
    if r.success:
        assert hits[-1] and not any(hits[:-1])
    else:
        assert t[-1] == pytest.approx(sc.time_limit_s)
    success, _clear, problems = verify.verify_steps(sc, r.steps, claimed_success=r.success)
    assert success == r.success and not any("claimed" in p for p in problems)


def test_goal_misses_name_what_fails(scenes):
    sc = scenes["ZAM_Tutorial-1_1_T-1.xml"]
    wp = sc.mission.waypoints[0]
    assert sc.world.goal_misses(wp, 3.6) == []
    assert sc.world.goal_misses(wp, 3.0) == ["time_step"]
    assert sc.world.goal_misses([wp[0], 5.0, wp[2], wp[3]], 3.6) == ["position"]  # lane 2
    assert sc.world.goal_misses([wp[0], wp[1], 1.5, wp[3]], 3.6) == ["orientation"]
