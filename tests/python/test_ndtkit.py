# SPDX-License-Identifier: BSD-3-Clause
"""The ndtkit Python module: arrays in and out bit for bit, bad input raised as exceptions, and
the same results as the command line (`ndtkit register`, `map build`, `localize`) on the same
inputs."""
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import ndtkit

NDTKIT = os.environ.get("NDTKIT_BIN", "build/apps/ndtkit")
SCENARIOS = Path(os.environ.get("NDTKIT_SCENARIOS", "config/scenarios"))


def cli(*args):
    out = subprocess.run([NDTKIT, *map(str, args)], check=True, capture_output=True, text=True)
    return out.stdout


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """A 0.5 s simulated suburban drive pair written by `ndtkit sim`, and the NDT map of its map
    drive written by `ndtkit map build`."""
    d = tmp_path_factory.mktemp("sim")
    cli("sim", "--scenario", "suburban", "--duration", "0.5", "-o", d)
    cli("map", "build", "--sequence", d / "february", "--cell-size", "1", "-o", d / "cli.ndtmap")
    return d


def test_arrays_round_trip_bit_exactly(tmp_path):
    rng = np.random.default_rng(7)
    xyz = (rng.standard_normal((1000, 3)) * 50).astype(np.float32)
    xyz[0] = [np.float32(1e-38), np.float32(-3.4e38), np.nextafter(np.float32(1), np.float32(2))]
    inten = rng.random(1000, dtype=np.float32)
    labels = rng.integers(0, 2**32, 1000, dtype=np.uint64).astype(np.uint32)
    c = ndtkit.PointCloud(xyz, intensity=inten, labels=labels)
    assert c.xyz.tobytes() == xyz.tobytes()
    assert c.intensity.tobytes() == inten.tobytes()
    assert c.labels.tobytes() == labels.tobytes()
    # The arrays are views of the cloud's memory: no copy, read-only, keeping the cloud alive.
    view = c.xyz
    assert not view.flags.writeable and not view.flags.owndata
    del c
    assert view.tobytes() == xyz.tobytes()
    # Through a file and back.
    small = ndtkit.PointCloud(xyz[1:], intensity=inten[1:])
    ndtkit.write_cloud(str(tmp_path / "c.pcd"), small)
    back = ndtkit.read_cloud(str(tmp_path / "c.pcd"))
    assert back.xyz.tobytes() == xyz[1:].tobytes()


def test_bad_input_raises():
    good = np.zeros((10, 3), np.float32)
    with pytest.raises(TypeError, match="xyz"):
        ndtkit.PointCloud(np.zeros((10, 3), np.int32))
    with pytest.raises(ValueError, match="shape"):
        ndtkit.PointCloud(np.zeros((10, 2), np.float32))
    bad = good.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ndtkit.InvalidArgument, match="not finite"):
        ndtkit.PointCloud(bad)
    with pytest.raises(ValueError, match="intensity"):
        ndtkit.PointCloud(good, intensity=np.zeros(9, np.float32))
    empty = ndtkit.PointCloud(np.zeros((0, 3), np.float32))
    with pytest.raises(ndtkit.InvalidArgument, match="empty"):
        ndtkit.Target.from_cloud(empty)
    target = ndtkit.Target.from_cloud(ndtkit.PointCloud(np.random.rand(5000, 3).astype(np.float32)))
    with pytest.raises(ValueError, match="empty"):
        ndtkit.register(target, empty)
    with pytest.raises(ValueError, match="rigid"):
        ndtkit.register(target, ndtkit.PointCloud(good + 1), init=np.ones((4, 4)))
    with pytest.raises(OSError, match="nothing.ndtmap"):
        ndtkit.MapFile.read("/nonexistent/nothing.ndtmap")
    with pytest.raises(ndtkit.ConfigError):
        ndtkit.Config().apply_yaml("registration:\n  max_iterations: -3\n") or \
            ndtkit.Config().validate()


def test_a_damaged_map_file_is_a_format_error(sim, tmp_path):
    data = bytearray((sim / "cli.ndtmap").read_bytes())
    data[len(data) // 2] ^= 0x40
    (tmp_path / "bad.ndtmap").write_bytes(bytes(data))
    with pytest.raises(ndtkit.FormatError, match="bad.ndtmap"):
        ndtkit.MapFile.read(str(tmp_path / "bad.ndtmap"))


def test_register_equals_the_command_line(sim, tmp_path):
    drive = ndtkit.open_drive(str(sim / "june"))
    ndtkit.write_cloud(str(tmp_path / "a.pcd"), drive[0])
    ndtkit.write_cloud(str(tmp_path / "b.pcd"), drive[3])
    a, b = ndtkit.read_cloud(str(tmp_path / "a.pcd")), ndtkit.read_cloud(str(tmp_path / "b.pcd"))
    truth = np.linalg.inv(drive.poses[0]) @ drive.poses[3]
    # From 0.3 m and 0.2 m off the truth (scan-to-scan registration needs a start near it).
    x, y, z = truth[:3, 3] + [0.3, -0.2, 0.0]
    yaw = np.degrees(np.arctan2(truth[1, 0], truth[0, 0]))
    start = f"{x!r} {y!r} {z!r} 0 0 {yaw!r}"
    init = ndtkit.parse_pose(start)
    assert np.allclose(init[:3, 3], [x, y, z])
    for method in ("p2d", "d2d"):
        j = json.loads(cli("register", "--target", tmp_path / "a.pcd", "--source",
                           tmp_path / "b.pcd", "--method", method, "--init", start, "--json"))
        r = ndtkit.register(ndtkit.Target.from_cloud(a), b, method=method, init=init)
        assert np.array_equal(r["T_target_source"].ravel(), np.array(j["T_target_source"]))
        for key in ("iterations", "evaluations", "score", "correspondences", "judgement",
                    "converged", "nvtl", "inlier_share", "transform_probability"):
            assert r[key] == j[key], key
        assert np.array_equal(r["hessian"].ravel(), np.array(j["hessian"]))
        assert r["converged"]
        assert np.linalg.norm(r["T_target_source"][:3, 3] - truth[:3, 3]) < 0.05


def test_map_build_and_files_equal_the_command_line(sim, tmp_path):
    m = ndtkit.build_map(ndtkit.open_drive(str(sim / "february")), "ndt")
    m.write(str(tmp_path / "py.ndtmap"))
    assert (tmp_path / "py.ndtmap").read_bytes() == (sim / "cli.ndtmap").read_bytes()
    r = ndtkit.MapFile.read(str(sim / "cli.ndtmap"))
    assert len(r) == len(m) and r.type == "ndt" and r.cell_size_m == 1.0
    assert r.means.shape == (len(r), 3) and r.covariances.shape == (len(r), 6)
    assert (r.counts >= 5).all()
    r.geodetic_origin = (60.45, 22.27, 25.0)
    r.write(str(tmp_path / "geo.ndtmap"))
    assert ndtkit.MapFile.read(str(tmp_path / "geo.ndtmap")).geodetic_origin == (60.45, 22.27, 25.0)


def test_localize_equals_the_command_line_and_steps(sim, tmp_path):
    j = json.loads(cli("localize", "--map", sim / "cli.ndtmap", "--sequence", sim / "june",
                       "-o", tmp_path / "cli.tum", "--json"))
    rows = np.loadtxt(tmp_path / "cli.tum")
    drive = ndtkit.open_drive(str(sim / "june"))
    r = ndtkit.localize(str(sim / "cli.ndtmap"), drive)
    assert r["ok"] == j["ok"] and r["ok"] >= 3
    assert np.array_equal(np.array(r["stamps"]), rows[:, 0])
    assert np.array_equal(r["poses"][:, :3, 3], rows[:, 1:4])
    # Stepped scan by scan from the same start, the localizer gives the same first poses.
    loc = ndtkit.Localizer(ndtkit.Target.from_map_file(str(sim / "cli.ndtmap")))
    loc.reset(drive.poses[0], drive.stamps[0],
              motion_per_scan=np.linalg.inv(drive.poses[0]) @ drive.poses[1])
    est = [loc.step(drive[i], drive.stamps[i]) for i in range(3)]
    assert all(e["ok"] for e in est)
    ape = ndtkit.ape(drive.poses[:3], np.array([e["T_map_lidar"] for e in est]))
    assert max(ape) < 0.1
    assert ndtkit.ape(drive.poses, drive.poses) == [0.0] * len(drive)


def test_simulated_drives_are_iterable_and_match_their_folder(sim):
    sc = SCENARIOS / "suburban.yaml"
    gen = ndtkit.simulate(str(sc), 0)
    folder = ndtkit.open_drive(str(sim / "february"))
    assert gen.has_labels and gen.has_point_times and gen.has_poses
    first = next(iter(gen))
    assert first.xyz.tobytes() == folder[0].xyz.tobytes()
    assert np.array_equal(gen.poses[: len(folder)], folder.poses)
    assert gen[-1].xyz.shape[1] == 3
    with pytest.raises(IndexError):
        gen[len(gen)]


def test_cloud_maps_equal_the_command_line(sim, tmp_path):
    drive = ndtkit.open_drive(str(sim / "february"))
    ndtkit.write_cloud(str(tmp_path / "c.pcd"), drive[1])
    cloud = ndtkit.read_cloud(str(tmp_path / "c.pcd"))
    for kind in ("ndt", "ea-ndt"):
        cli("map", "build", "--cloud", tmp_path / "c.pcd", "--type", kind, "--cloud-frame",
            cloud.frame, "-o", tmp_path / f"cli-{kind}.ndtmap")
        ndtkit.build_cloud_map(cloud, kind).write(str(tmp_path / f"py-{kind}.ndtmap"))
        assert (tmp_path / f"py-{kind}.ndtmap").read_bytes() == \
            (tmp_path / f"cli-{kind}.ndtmap").read_bytes(), kind
    with pytest.raises(ValueError, match="type"):
        ndtkit.build_cloud_map(cloud, "voxels")


def test_roadview_metrics():
    drive = ndtkit.simulate(str(SCENARIOS / "suburban.yaml"), 1)
    ref = drive.poses[:20]
    est = ref.copy()
    est[:, 0, 3] += 0.3  # 0.3 m along x everywhere
    est[5, 1, 3] += 2.0  # one scan 2 m off: not a success at 1 m
    r = ndtkit.evaluate_positioning(ref, est)
    assert r["scans"] == 20 and r["successful"] == 19 and r["success_pct"] == 95.0
    assert abs(r["ate_pos_success_m"] - 0.3) < 1e-9
    assert abs(r["pos_err_m"][5] - np.hypot(0.3, 2.0)) < 1e-9
