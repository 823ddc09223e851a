"""The distributed map on loopback: a map server process and vehicle processes
(`mavcore serve`, `mavcore slam --connect`) on a short generated sequence, compared
with the in-process run; faults (server killed and restarted, a vehicle killed),
late join, a link cut for seconds (a relay), a wrong password over TLS,
the planner maps. Every process is stopped at the end (fixtures)."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from distributed_harness import (
    LinkRelay,
    Processes,
    read_yaml,
    serve_args,
    sub_sequence,
    vehicle_args,
    wait_until,
)
from mavcore.io.sequence import open_sequence
from mavcore.io.trajectory import read_tum_trajectory
from mavcore.net.config import load_configs
from mavcore.slam.config import SlamConfig
from mavcore.slam.run import run_slam, run_slam_vehicles

RUN_TIMEOUT = 240


def sync_config(path: Path, extra: str = "") -> Path:
    """Deterministic mapping: the server maps each keyframe before acknowledging it
    and the vehicle waits for that map, as the local synchronous mapper does."""
    path.write_text("mapper:\n  synchronous: true\n" + extra)
    return path


def start_server(processes: Processes, endpoint: str, map_dir: Path, config: Path):
    p = processes.start("server", *serve_args(endpoint, map_dir, config))
    assert wait_until(lambda: (map_dir / "status.yaml").exists(), 30), processes.log(p)
    return p


def finish(processes: Processes, p: subprocess.Popen, timeout: float = RUN_TIMEOUT) -> None:
    try:
        p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail(f"vehicle did not finish in {timeout} s:\n{processes.log(p)[-3000:]}")
    assert p.returncode == 0, processes.log(p)[-3000:]


def positions(path: Path) -> np.ndarray:
    return read_tum_trajectory(path).positions


@pytest.mark.parametrize("codec", ["lossless", "compact"])
def test_one_vehicle_tracks_as_in_process(
    codec: str, xyz_clean: Path, endpoint: str, tmp_path: Path, processes: Processes
) -> None:
    config = sync_config(tmp_path / "sync.yaml", f"net:\n  keyframe_codec: {codec}\n")
    server = start_server(processes, endpoint, tmp_path / "map", config)
    v = processes.start("uav1", *vehicle_args(xyz_clean, endpoint, "uav1", tmp_path / "v1", config))
    finish(processes, v)
    metrics = read_yaml(tmp_path / "v1" / "metrics.yaml")
    assert metrics["keyframes_sent"] == metrics["keyframes_acknowledged"] >= 3
    assert metrics["keyframes_resent"] == 0 and metrics["keyframes_unacknowledged"] == 0
    server.send_signal(signal.SIGTERM)
    assert server.wait(timeout=30) == 0, processes.log(server)
    status = read_yaml(tmp_path / "map" / "status.yaml")
    assert status["vehicles"]["uav1"]["keyframes_received"] == metrics["keyframes_sent"]
    assert status["vehicles"]["uav1"]["duplicates"] == 0
    assert metrics["keyframe_codec"] == codec

    slam_config = load_configs(config)[0]
    local = run_slam(open_sequence(xyz_clean), slam_config, progress=False)
    remote = read_tum_trajectory(tmp_path / "v1" / "trajectory.txt")
    np.testing.assert_array_equal(remote.timestamps, local.trajectory.timestamps)
    if codec == "compact":
        # The server's keyframes are the decoded WebP images (their corners and
        # patches differ a little from the vehicle's): measured, coordinates up to 1.4 mm apart.
        error = np.linalg.norm(remote.positions - local.trajectory.positions, axis=1)
        assert error.max() < 0.004, error.max()
        return
    # The replica is the server's map bit for bit and the keyframes are mapped in the
    # same order with the same search counts: the same poses.
    # (trajectory.txt has 9 decimals.)
    np.testing.assert_allclose(remote.positions, local.trajectory.positions, rtol=0, atol=1e-9)
    assert metrics["keyframes"] == len(local.slam.keyframes())


def test_planners_get_maps_of_the_servers_keyframes(
    xyz_clean: Path, endpoint: str, tmp_path: Path, processes: Processes
) -> None:
    """A planner subscribed to the server's notices fetches the occupancy, cube and
    dense maps (query): they are the maps of the server's keyframes at their final
    poses, and the SLAM points lie on the occupied surfaces of the depth maps."""
    from mavcore import _core
    from mavcore.cli.main import app
    from mavcore.mapping.cubes import CubeMap
    from mavcore.mapping.occupancy import Occupancy, OccupancyMap
    from mavcore.net.planner import PlannerMapClient, build_from_map_state
    from mavcore.net.transport import NetConfig
    from typer.testing import CliRunner

    config = sync_config(tmp_path / "sync.yaml")
    map_dir = tmp_path / "map"
    status = map_dir / "status.yaml"
    server = start_server(processes, endpoint, map_dir, config)
    notices: list[dict] = []
    with PlannerMapClient(NetConfig(connect=[endpoint]), on_change=notices.append) as planner:
        v = processes.start(
            "uav1", *vehicle_args(xyz_clean, endpoint, "uav1", tmp_path / "v1", config), "-n", "30"
        )
        finish(processes, v)
        seq = read_yaml(status)["map"]["update_seq"]
        assert wait_until(lambda: bool(notices) and notices[-1]["seq"] == seq, 30)
        maps = planner.fetch()
        cli = CliRunner().invoke(
            app, ["map", "fetch", "--connect", endpoint, "--out", str(tmp_path / "fetched")]
        )
        assert cli.exit_code == 0, cli.output
    server.send_signal(signal.SIGTERM)
    assert server.wait(timeout=30) == 0
    seqs = [n["seq"] for n in notices]
    assert seqs == sorted(seqs)  # in map order
    assert len(notices) >= 2 and maps.seq == seq
    assert maps.keyframes == read_yaml(status)["map"]["keyframes"] >= 3

    system = _core.SlamSystem.load(str(map_dir / "map.mavmap"), SlamConfig().to_core())
    state = _core.export_map_state(system, lambda kf: True)
    local = build_from_map_state(state)
    assert maps.keyframes == len(state["kf_id"])
    written = tmp_path / "fetched"
    np.testing.assert_array_equal(
        OccupancyMap.load(written / "occupancy.bt").cells(), maps.occupancy.cells()
    )
    assert len(CubeMap.load(written / "cubes.txt")) == len(maps.cubes)
    assert (written / "dense.ply").stat().st_size > 0
    np.testing.assert_array_equal(maps.dense, local.dense.points)
    np.testing.assert_array_equal(maps.occupancy.cells(), local.occupancy.cells())
    fetched, built = maps.cubes.cubes().sorted(), local.cubes.cubes().sorted()
    np.testing.assert_allclose(fetched.centres, built.centres, atol=1e-6)
    np.testing.assert_array_equal(fetched.states, built.states)
    np.testing.assert_array_equal(fetched.inliers, built.inliers)
    np.testing.assert_array_equal(maps.sparse, state["pt_position"])
    # The bundle-adjusted points (from corners) against the occupancy (from depths):
    # measured here (30 frames, 2098 points): 98.0 % in occupied cells, 1.7 % in free
    # ones (corners on depth edges), 0.3 % unknown.
    codes = maps.occupancy.state_at(maps.sparse)
    assert np.mean(codes == Occupancy.FREE) <= 0.05, np.bincount(codes)
    assert np.mean(codes == Occupancy.OCCUPIED) >= 0.9, np.bincount(codes)


def ate(metrics_path: Path) -> float:
    return float(read_yaml(metrics_path)["ate_rmse_m"])


def test_two_vehicles_and_a_late_join(
    xyz_clean: Path, endpoint: str, tmp_path: Path, processes: Processes
) -> None:
    """Vehicle 2 flies vehicle 1's path from frame 20 on, started when vehicle 1 has
    mapped a few keyframes (it joins by relocalization in the server's map), then a
    third vehicle joins after both have finished and gets the whole map."""
    config = sync_config(tmp_path / "sync.yaml")
    second = sub_sequence(xyz_clean, tmp_path / "second", 20)
    start_server(processes, endpoint, tmp_path / "map", config)
    status = tmp_path / "map" / "status.yaml"
    v1 = processes.start(
        "uav1", *vehicle_args(xyz_clean, endpoint, "uav1", tmp_path / "v1", config)
    )
    assert wait_until(lambda: read_yaml(status).get("map", {}).get("keyframes", 0) >= 1, 120)
    v2 = processes.start("uav2", *vehicle_args(second, endpoint, "uav2", tmp_path / "v2", config))
    finish(processes, v1)
    finish(processes, v2)
    m1, m2 = (read_yaml(tmp_path / v / "metrics.yaml") for v in ("v1", "v2"))
    for m in (m1, m2):
        assert m["keyframes_sent"] == m["keyframes_acknowledged"]
        assert m["tracked_fraction"] == 1.0
    assert m2["first_pose_frame"] <= 1  # relocalized in vehicle 1's map at once
    map_status = read_yaml(status)
    assert map_status["vehicles"]["uav2"]["tracker"] == 1

    # In-process, the same two sequences interleaved by timestamp in one map.
    cfg = SlamConfig.load(config)
    both = run_slam_vehicles([open_sequence(xyz_clean), open_sequence(second)], cfg, progress=False)
    from mavcore.slam.report import write_outputs

    local_ate = []
    for i, (run, seq) in enumerate(zip(both.runs, (xyz_clean, second))):
        local_ate.append(
            write_outputs(run, open_sequence(seq), tmp_path / f"local{i}")["ate_rmse_m"]
        )
    # The vehicles' frames interleave differently across processes than in one, so the
    # maps differ a little; measured here: within 0.3 mm of the in-process ATE.
    for remote, local in zip((m1["ate_rmse_m"], m2["ate_rmse_m"]), local_ate):
        assert remote <= local + 0.0005, (remote, local)

    # Its first frames show what the snapshot brings: 10 of them.
    v3 = processes.start(
        "uav3", *vehicle_args(second, endpoint, "uav3", tmp_path / "v3", config), "-n", "10"
    )
    finish(processes, v3)
    m3 = read_yaml(tmp_path / "v3" / "metrics.yaml")
    assert m3["map_snapshots"] >= 1 and m3["first_pose_frame"] == 0
    assert m3["tracked_fraction"] == 1.0


def test_server_killed_and_restarted_loses_and_duplicates_nothing(
    xyz_clean: Path, endpoint: str, tmp_path: Path, processes: Processes
) -> None:
    config = tmp_path / "async.yaml"
    config.write_text("mapper:\n  synchronous: false\n")
    map_dir = tmp_path / "map"
    server = start_server(processes, endpoint, map_dir, config)
    v = processes.start("uav1", *vehicle_args(xyz_clean, endpoint, "uav1", tmp_path / "v1", config))
    status = map_dir / "status.yaml"
    assert wait_until(lambda: read_yaml(status).get("map", {}).get("keyframes", 0) >= 2, 120)
    server.kill()  # SIGKILL: no chance to save or say goodbye
    server.wait(timeout=10)
    server = start_server(processes, endpoint, map_dir, config)
    finish(processes, v)
    metrics = read_yaml(tmp_path / "v1" / "metrics.yaml")
    assert metrics["keyframes_unacknowledged"] == 0
    assert metrics["keyframes_sent"] == metrics["keyframes_acknowledged"]
    server.send_signal(signal.SIGTERM)
    assert server.wait(timeout=30) == 0
    s = read_yaml(status)
    assert s["restarts"] == 1
    # Each keyframe inserted exactly once: what the server counts (saved with the map)
    # is what the vehicle sent; resent ones already in the map were dropped.
    assert s["vehicles"]["uav1"]["keyframes_received"] == metrics["keyframes_sent"]
    assert metrics["tracked_fraction"] == 1.0


def vehicle_status(status: Path) -> dict:
    return read_yaml(status).get("vehicles", {}).get("uav1", {})


def map_timestamps(map_dir: Path) -> list[float]:
    from mavcore import _core

    system = _core.SlamSystem.load(str(map_dir / "map.mavmap"), SlamConfig().to_core())
    return [k["timestamp"] for k in system.keyframes()]


def test_killed_vehicle_is_stale_within_a_second_and_rejoins(
    xyz_clean: Path, endpoint: str, tmp_path: Path, processes: Processes
) -> None:
    """uav1 is SIGKILLed while flying frames 0-34, marked stale, then restarted under
    its name on frames 40-59: it relocalizes in the server's map on its first frame,
    its new process numbers its keyframes anew (epoch) and every one of them is
    inserted exactly once."""
    config = tmp_path / "async.yaml"
    config.write_text("mapper:\n  synchronous: false\n")
    map_dir = tmp_path / "map"
    status = map_dir / "status.yaml"
    server = start_server(processes, endpoint, map_dir, config)
    args = vehicle_args(xyz_clean, endpoint, "uav1", tmp_path / "v1", config)
    v = processes.start("uav1", *args, "-n", "35", "--fps", "15")
    assert wait_until(lambda: read_yaml(status).get("map", {}).get("keyframes", 0) >= 2, 60)
    assert wait_until(lambda: bool(vehicle_status(status).get("alive")), 10)
    assert v.poll() is None, "the vehicle finished before it could be killed"
    killed = time.time()
    v.kill()
    assert wait_until(lambda: not vehicle_status(status).get("alive"), 5, poll=0.01)
    assert vehicle_status(status)["stale_since"] - killed < 1.0
    time.sleep(0.5)  # what the dead process had on the wire is processed by now
    received_before = vehicle_status(status)["keyframes_received"]

    later = sub_sequence(xyz_clean, tmp_path / "later", 40)
    again = processes.start(
        "uav1-again", *vehicle_args(later, endpoint, "uav1", tmp_path / "v1b", config)
    )
    finish(processes, again)
    m = read_yaml(tmp_path / "v1b" / "metrics.yaml")
    assert m["first_pose_frame"] == 0 and m["tracked_fraction"] == 1.0  # relocalized
    assert m["keyframes_sent"] == m["keyframes_acknowledged"] >= 1
    server.send_signal(signal.SIGTERM)
    assert server.wait(timeout=30) == 0
    s = vehicle_status(status)
    assert s["rejoins"] == 1 and s["tracker"] == 0
    assert s["keyframes_received"] == received_before + m["keyframes_sent"]  # none lost
    stamps = map_timestamps(map_dir)
    assert len(stamps) == len(set(stamps))  # none inserted twice


def test_link_dropped_for_seconds_recovers(
    xyz_clean: Path, endpoint: str, tmp_path: Path, processes: Processes
) -> None:
    """uav1 reaches the server through a relay whose link is cut for 3 s mid-flight
    (LinkRelay: no bytes either way, reconnections refused): the server marks it
    stale, the vehicle keeps tracking on its replica, reconnects when the link is
    back, resends what was not acknowledged, and no keyframe is lost or duplicated."""
    config = tmp_path / "async.yaml"
    config.write_text("mapper:\n  synchronous: false\n")
    map_dir = tmp_path / "map"
    status = map_dir / "status.yaml"
    server = start_server(processes, endpoint, map_dir, config)
    relay = LinkRelay(int(endpoint.rsplit(":", 1)[1]))
    try:
        v = processes.start(
            "uav1",
            *vehicle_args(xyz_clean, relay.endpoint, "uav1", tmp_path / "v1", config),
            "--fps", "10",
        )  # fmt: skip
        assert wait_until(lambda: read_yaml(status).get("map", {}).get("keyframes", 0) >= 2, 60)
        assert wait_until(lambda: bool(vehicle_status(status).get("alive")), 10)
        cut = time.monotonic()
        relay.down()
        assert wait_until(lambda: not vehicle_status(status).get("alive"), 5, poll=0.01)
        stale_after = time.monotonic() - cut
        received_in_outage = vehicle_status(status)["keyframes_received"]
        time.sleep(max(0.0, 3.0 - (time.monotonic() - cut)))
        relay.up()
        assert v.poll() is None, "the vehicle finished during the outage"
        assert wait_until(lambda: bool(vehicle_status(status).get("alive")), 15)
        finish(processes, v)
    finally:
        relay.close()
    m = read_yaml(tmp_path / "v1" / "metrics.yaml")
    assert 0.5 < stale_after < 2.0  # the 0.8 s lease, not a closed socket
    assert relay.connections >= 2  # it reconnected
    assert m["tracked_fraction"] == 1.0  # tracking never waited for the link
    assert m["keyframes_sent"] == m["keyframes_acknowledged"] and m["keyframes_resent"] >= 1
    server.send_signal(signal.SIGTERM)
    assert server.wait(timeout=30) == 0
    s = vehicle_status(status)
    assert s["keyframes_received"] == m["keyframes_sent"] > received_in_outage
    assert s["rejoins"] == 0
    stamps = map_timestamps(map_dir)
    assert len(stamps) == len(set(stamps))


def test_wrong_password_is_refused_over_tls(
    xyz_clean: Path, endpoint: str, tls_files: Path, tmp_path: Path, processes: Processes
) -> None:
    """The server listens on a TLS endpoint with a user list, both through --config
    (paths relative to the file); a vehicle with the wrong password is refused, one
    with the right password and the CA's certificate maps."""
    import shutil

    for name in ("ca.pem", "server.pem", "server.key"):
        shutil.copy(tls_files / name, tmp_path / name)
    tls = "tls/localhost:" + endpoint.rsplit(":", 1)[1]
    (tmp_path / "users.txt").write_text("uav1:secret\n")
    server_config = tmp_path / "server.yaml"
    server_config.write_text(
        "net:\n  credentials_file: users.txt\n  tls_certificate: server.pem\n"
        "  tls_private_key: server.key\n"
    )
    good = tmp_path / "good.yaml"
    good.write_text("net:\n  user: uav1\n  password: secret\n  tls_root_ca_certificate: ca.pem\n")
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "net:\n  user: uav1\n  password: guess\n  tls_root_ca_certificate: ca.pem\n"
        "  connect_timeout_ms: 1000\n"
    )
    start_server(processes, tls, tmp_path / "map", server_config)
    intruder = processes.start(
        "intruder", *vehicle_args(xyz_clean, tls, "uav1", tmp_path / "bad", bad), "-n", "5"
    )
    intruder.wait(timeout=60)
    assert intruder.returncode == 3
    assert "cannot open the network session" in processes.log(intruder)
    status = read_yaml(tmp_path / "map" / "status.yaml")
    assert "uav1" not in status.get("vehicles", {})
    v = processes.start(
        "uav1", *vehicle_args(xyz_clean, tls, "uav1", tmp_path / "v1", good), "-n", "5"
    )
    finish(processes, v)
    assert read_yaml(tmp_path / "v1" / "metrics.yaml")["keyframes_acknowledged"] >= 1
