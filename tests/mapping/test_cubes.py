"""The thesis' cube map (3.5.3): transitions, target rays, vanishing, file round trip."""

from __future__ import annotations

import numpy as np
import pytest
from mavcore.errors import DataFormatError
from mavcore.mapping import CubeConfig, CubeMap, CubeState, PointCloud, depth_to_cloud

from .conftest import BOX_CENTRE, SMALL_CAMERA, cell_keys, shell_cells


def cloud(points, origin) -> PointCloud:
    return PointCloud(
        np.asarray(points, np.float32).reshape(-1, 3), None, np.asarray(origin, float)
    )


EYE = np.array([0.05, 0.05, 0.05])


def test_box_cubes_lie_on_the_box(box_views):
    _, views = box_views
    cubes = CubeMap(CubeConfig(obstacle_threshold=5))
    for k, (depth, T) in enumerate(views):
        cubes.insert(depth_to_cloud(depth, SMALL_CAMERA, T), time=float(k))
    c = cubes.cubes()
    solid = c.centres[np.isin(c.states, [CubeState.OCCUPIED, CubeState.OBSTACLE])]
    assert cell_keys(solid) <= shell_cells()
    assert c.count(CubeState.OBSTACLE) > 100
    # The box interior was never observed; the space between camera and box is free.
    assert cubes.state_at(BOX_CENTRE)[0] == CubeState.UNKNOWN
    eye = views[0][1][:3, 3]
    assert cubes.state_at((eye + BOX_CENTRE) / 2)[0] == CubeState.FREE
    # Along a segment from a camera into the box the first solid cube is an obstacle.
    line = cubes.along(eye, BOX_CENTRE)
    first = np.flatnonzero(line.states != CubeState.FREE)[0]
    assert line.states[first] == CubeState.OBSTACLE and line.blocked()


def test_transitions_free_occupied_obstacle():
    cubes = CubeMap(CubeConfig(obstacle_threshold=4))
    p = [[0.05, 0.05, 1.05]]
    states = []
    for k in range(5):
        cubes.insert(cloud(p, EYE), time=0.1 * k)
        states.append(cubes.state_at(p)[0])
    assert states == [CubeState.OCCUPIED] * 3 + [CubeState.OBSTACLE] * 2
    row = cubes.in_box([0.0, 0.0, 1.0], [0.1, 0.1, 1.1])
    assert len(row) == 1 and row.inliers[0] == 5
    np.testing.assert_allclose(row.last_camera[0], EYE)
    assert row.last_time[0] == pytest.approx(0.4)


def test_target_makes_the_ray_cubes_ignored():
    cubes = CubeMap()
    cubes.insert(cloud([[0.05, 0.05, 0.55]] * 12, EYE), time=0.0)  # an obstacle in the way
    assert cubes.state_at([0.05, 0.05, 0.55])[0] == CubeState.OBSTACLE
    cubes.mark_target([[0.05, 0.05, 2.05]], EYE, time=1.0)
    line = cubes.along(EYE, [0.05, 0.05, 2.05])
    assert len(line) == 21
    assert np.all(line.states[:-1] == CubeState.IGNORED)
    assert line.states[-1] == CubeState.TARGET
    # A cube beside the ray keeps its state.
    assert cubes.state_at([0.25, 0.05, 1.05])[0] == CubeState.UNKNOWN


def test_vanishing_by_time_and_by_distance():
    cubes = CubeMap(CubeConfig(vanish_time=2.0, mark_free=False))
    cubes.insert(cloud([[0.05, 0.05, 1.05]], EYE), time=0.0)
    cubes.insert(cloud([[1.05, 0.05, 1.05]], EYE), time=1.5)
    assert cubes.update_pose(EYE, 2.5) == 1  # the first cube is 2.5 s old
    assert cubes.state_at([[0.05, 0.05, 1.05], [1.05, 0.05, 1.05]]).tolist() == [
        0,
        CubeState.OCCUPIED,
    ]

    cubes = CubeMap(CubeConfig(vanish_distance=1.0))
    cubes.insert(cloud([[0.05, 0.05, 1.05]], EYE), time=0.0)
    n = len(cubes)
    assert cubes.update_pose(EYE + [0.6, 0, 0], 1.0) == 0
    assert cubes.update_pose(EYE, 2.0) == n  # 1.2 m travelled, back at the start
    assert len(cubes) == 0 and cubes.odometer == pytest.approx(1.2)


def test_file_round_trip(tmp_path):
    cubes = CubeMap(CubeConfig(obstacle_threshold=3))
    cubes.insert(cloud([[0.05, 0.05, 1.05]] * 3 + [[0.35, -0.15, 1.25]], EYE), time=2.0)
    cubes.mark_target([[0.45, 0.45, 1.55]], EYE + [0.1, 0, 0], time=3.0)
    path = cubes.save(tmp_path / "cubes.txt")
    assert path.read_text().startswith("# mavcore cube map 1\n")
    back = CubeMap.load(path)
    assert back.config.obstacle_threshold == 3 and back.odometer == pytest.approx(cubes.odometer)
    a, b = cubes.cubes(), back.cubes()
    order_a, order_b = np.lexsort(a.centres.T), np.lexsort(b.centres.T)
    np.testing.assert_allclose(a.centres[order_a], b.centres[order_b], atol=1e-6)
    for name in ("states", "inliers"):
        np.testing.assert_array_equal(getattr(a, name)[order_a], getattr(b, name)[order_b])
    np.testing.assert_allclose(a.last_time[order_a], b.last_time[order_b])
    for state in CubeState:
        assert a.count(state) == b.count(state)


def test_bad_input(tmp_path):
    with pytest.raises(ValueError):
        CubeConfig(cube_size=0.0)
    cubes = CubeMap()
    cubes.insert(cloud([[0.05, 0.05, 1.05]], EYE), time=5.0)
    with pytest.raises(ValueError, match="time must not decrease"):
        cubes.insert(cloud([[0.05, 0.05, 1.05]], EYE), time=4.0)
    with pytest.raises(ValueError, match="lo <= hi"):
        cubes.in_box([1, 1, 1], [0, 0, 0])
    with pytest.raises(ValueError, match="point 0 is not finite"):  # was skipped silently
        cubes.mark_target([[np.nan, 0.0, 1.0]], EYE, time=6.0)
    assert cubes.cubes().count(CubeState.TARGET) == 0
    path = cubes.save(tmp_path / "c.txt")
    lines = path.read_text().splitlines()
    fields = lines[-1].split()
    fields[3] = "9"  # no such state
    lines[-1] = " ".join(fields)
    bad = tmp_path / "bad.txt"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFormatError, match=rf"bad.txt:{len(lines)}"):
        CubeMap.load(bad)
    other = tmp_path / "other.txt"
    other.write_text("1 2 3\n")
    with pytest.raises(DataFormatError, match="not a cube map"):
        CubeMap.load(other)


@pytest.mark.parametrize("free_weight, clean", [(0.1, True), (0.0, False)])
def test_outliers_in_a_long_hover(box_views, free_weight, clean):
    """A camera at rest for 200 clouds, 1% of each cloud's points moved to a random
    range in front of the surface: with rays wearing counts down no obstacle appears in
    free space; with the thesis' pure counting they pile up."""
    scene, views = box_views
    depth, T = views[0]
    cubes = CubeMap(CubeConfig(free_weight=free_weight))
    rng = np.random.default_rng(5)
    base = depth_to_cloud(depth, SMALL_CAMERA, T)
    for k in range(200):
        points = base.points.copy()
        bad = rng.random(len(points)) < 0.01
        points[bad] = base.origin + (points[bad] - base.origin) * rng.uniform(
            0.2, 0.9, (bad.sum(), 1)
        )
        cubes.insert(PointCloud(points, None, base.origin), time=0.1 * k)
    c = cubes.cubes()
    obstacles = c.centres[c.states == CubeState.OBSTACLE]
    in_free = np.sum(scene.distance_to_surface(obstacles) > np.sqrt(3) / 2 * 0.1 + 1e-6)
    assert (in_free == 0) == clean
    assert len(obstacles) > 30  # the box itself stays an obstacle


def test_planner_thread_queries_while_mapping(box_views):
    """Inserts release the GIL; a second thread's queries meanwhile see whole cubes."""
    import threading

    _, views = box_views
    cubes = CubeMap()
    clouds = [depth_to_cloud(d, SMALL_CAMERA, T) for d, T in views]
    stop = threading.Event()
    seen: list[int] = []

    unknown: list[int] = []  # asserts in a thread would not fail the test

    def planner() -> None:
        while not stop.is_set() or not seen:
            c = cubes.cubes()
            unknown.append(c.count(CubeState.UNKNOWN))
            seen.append(len(c))

    thread = threading.Thread(target=planner)
    thread.start()
    for k in range(3):
        for i, cloud in enumerate(clouds):
            cubes.insert(cloud, time=k * 10.0 + i)
    stop.set()
    thread.join()
    assert seen and max(seen) <= len(cubes) and not any(unknown)
