"""The module and the command on the same files: the same loading defaults (nothing cropped that
the caller did not ask to crop), georeferenced clouds placed by their own frame, the same points,
distances and error texts."""

import numpy as np
import pytest

import craneguard as cg
from conftest import SOURCE, cli_error, cli_json, run_cli, third_party

GRABBER = SOURCE / "models/hiab_xs033/meshes/grabber.stl"
PCL_CLOUDS = ["scans/pcl/bun0.pcd", "scans/pcl/cube.ply", "scans/pcl/milk.pcd",
              "scans/pcl/table_scene_mug_stereo_textured.pcd", "scans/pcl_data/room_scan1.pcd"]
# A terrain patch in UTM coordinates (zone 33N-like easting, a northing far beyond 1e6 m).
UTM_ORIGIN = np.array([512345.678, 6712345.432, 87.25])


def _sorted_rows(a):
    a = np.asarray(a, dtype=np.float64)
    return a[np.lexsort(a.T[::-1])]


def _scan(path, tmp_path, *args):
    out = tmp_path / "cli.ply"
    j = cli_json("scan", "--input", path, "-o", out, *args)
    return j, cg.read_cloud(str(out))


@pytest.mark.parametrize("relative", PCL_CLOUDS)
def test_load_environment_keeps_what_the_command_keeps(tmp_path, relative):
    path = third_party(relative)
    j, cli_cloud = _scan(path, tmp_path)
    env = cg.load_environment(str(path))
    r = env.report
    # No hidden working area: the room scan reaches beyond 10 m and keeps every point.
    assert j["removed"]["outside_working_area"] == 0
    assert (r.points_in_file, r.raw_points, r.in_working_area, r.after_self_filter, r.points) == (
        j["points_in_file"], j["raw_points"], j["in_working_area"], j["after_self_filter"], j["points"])
    removed = j["removed"]
    assert (r.dropped_non_finite, r.outside_working_area, r.self_filtered, r.outliers, r.thinned) == (
        removed["non_finite"], removed["outside_working_area"], removed["self_filter"], removed["isolated_returns"], removed["thinning"])
    assert r.points == len(cli_cloud) > 0
    np.testing.assert_allclose(_sorted_rows(env.cloud.points_W()), _sorted_rows(cli_cloud.points_W()), rtol=0, atol=1e-6)
    lo, hi = env.bounds
    np.testing.assert_allclose(lo, cli_cloud.points_W().min(axis=0), atol=1e-6)
    np.testing.assert_allclose(hi, cli_cloud.points_W().max(axis=0), atol=1e-6)


def test_the_room_scan_reaches_beyond_the_old_default_area():
    # The check above would pass on a cloud inside ±10 m whatever the default: this one is not.
    cloud = cg.read_cloud(str(third_party("scans/pcl_data/room_scan1.pcd")))
    assert np.abs(cloud.points_W()).max() > 10.0
    assert cg.load_environment(str(third_party("scans/pcl_data/room_scan1.pcd"))).report.outside_working_area == 0


def test_an_asked_for_area_and_spacing_crop_as_the_command_does(tmp_path):
    path = third_party("scans/pcl_data/room_scan1.pcd")
    j, cli_cloud = _scan(path, tmp_path, "--area", -2, -2, -1, 2, 2, 3, "--spacing", 0.05)
    processing = cg.EnvironmentProcessing()
    processing.working_area = ([-2, -2, -1], [2, 2, 3])
    processing.min_spacing = 0.05
    env = cg.load_environment(str(path), cg.EnvironmentOptions(processing))
    assert env.report.outside_working_area == j["removed"]["outside_working_area"] > 0
    np.testing.assert_allclose(_sorted_rows(env.cloud.points_W()), _sorted_rows(cli_cloud.points_W()), rtol=0, atol=1e-6)


def test_voxel_clouds_and_units_match(tmp_path):
    path = third_party("scans/pcl/milk.pcd")
    j, cli_cloud = _scan(path, tmp_path, "--voxels", "--resolution", 0.01, "--units", 2)
    processing = cg.EnvironmentProcessing()
    processing.octomap_resolution = 0.01
    env = cg.load_environment(str(path), cg.EnvironmentOptions(processing, cloud_source="occupied_voxels", unit_m=2))
    assert env.report.points == j["points"] == len(cli_cloud)
    np.testing.assert_allclose(_sorted_rows(env.cloud.points_W()), _sorted_rows(cli_cloud.points_W()), rtol=0, atol=1e-6)


def test_an_octomap_loads_as_the_command_loads_it(tmp_path):
    bt = tmp_path / "milk.bt"
    run_cli("scan", "--input", third_party("scans/pcl/milk.pcd"), "--octomap", bt, "--resolution", 0.01)
    j, cli_cloud = _scan(bt, tmp_path)
    env = cg.load_environment(str(bt))
    assert env.octree is not None and env.report.map_resolution == pytest.approx(0.01)
    assert env.report.points == j["points"] == len(cli_cloud) > 0
    np.testing.assert_allclose(_sorted_rows(env.cloud.points_W()), _sorted_rows(cli_cloud.points_W()), rtol=0, atol=1e-6)


@pytest.fixture
def utm_terrain(tmp_path):
    """A 40 m × 40 m undulating terrain at UTM coordinates, written in double (ASCII XYZ)."""
    x, y = np.meshgrid(np.arange(-20, 20.01, 0.25), np.arange(-20, 20.01, 0.25))
    z = 0.5 * np.sin(x / 3) * np.cos(y / 4)
    p = UTM_ORIGIN + np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    path = tmp_path / "terrain_utm.xyz"
    np.savetxt(path, p, fmt="%.4f")
    return path, np.loadtxt(path)


def test_a_georeferenced_scan_loads_in_its_own_frame(tmp_path, utm_terrain):
    path, p_W = utm_terrain
    j, cli_cloud = _scan(path, tmp_path)
    env = cg.load_environment(str(path))
    assert env.cloud.has_local_origin and np.abs(env.cloud.X_W_local[:3, 3]).max() > 1e6
    # Bounds in the file's coordinates, the points within a millimetre of the file's numbers.
    lo, hi = env.bounds
    assert lo[1] > 6.7e6 and hi[1] < 6.8e6
    np.testing.assert_allclose(_sorted_rows(env.cloud.points_W()), _sorted_rows(cli_cloud.points_W()), rtol=0, atol=1e-6)
    kept = _sorted_rows(env.cloud.points_W())
    nearest = np.min(np.linalg.norm(kept[:, None, :2] - p_W[None, ::97, :2], axis=2), axis=0)
    assert nearest.max() < 0.03 + 1e-3  # every sampled file point has a kept point within the thinning spacing
    assert env.report.points == j["points"]


@pytest.mark.parametrize("backend", ["brute", "eobb"])
def test_a_query_at_utm_poses_equals_the_command_and_a_double_brute_force(utm_terrain, backend):
    path, p_W = utm_terrain
    # The grabber 1.2 m above the terrain near its middle: a northing the command used to refuse.
    pose = [UTM_ORIGIN[0] + 1.3, UTM_ORIGIN[1] - 2.1, UTM_ORIGIN[2] + 1.2, 0.1, -0.2, 0.3]
    j = cli_json("query", "--backend", backend, GRABBER, path, "--pose-a", *pose, "--margin", 3, "--repeat", 1)
    b = cg.create_backend({"backend": backend, "margin": 3})
    grabber = cg.load_object_file(str(GRABBER))
    terrain = cg.read_cloud(str(path))
    assert terrain.has_local_origin
    pair = b.add_pair(b.add_object(grabber), b.add_object(terrain))
    r = b.query(pair, pose, np.eye(4))
    assert r.distance == pytest.approx(j["distance_m"], abs=1e-9)
    np.testing.assert_allclose(r.p_WCa, j["p_A_W"], atol=1e-6)
    np.testing.assert_allclose(r.p_WCb, j["p_B_W"], atol=1e-6)
    # In each object's own frame: the terrain's is the file's (its pose is the identity here).
    np.testing.assert_allclose(r.p_BCb, j["p_B_B"], atol=1e-6)
    np.testing.assert_allclose(r.p_BCb, r.p_WCb, atol=1e-6)
    np.testing.assert_allclose(r.p_ACa, j["p_A_A"], atol=1e-6)
    assert np.abs(r.p_ACa).max() < 2.0  # on the grabber, in its mesh frame
    # Independently: every grabber sample placed in double against every file point.
    X = np.eye(4)
    X[:3, :3] = _rpy(*pose[3:])
    X[:3, 3] = pose[:3]
    g_W = grabber.points.points.astype(np.float64) @ X[:3, :3].T + X[:3, 3]
    near = p_W[np.linalg.norm(p_W[:, :2] - g_W[:, :2].mean(axis=0), axis=1) < 6]
    d = np.sqrt(((g_W[:, None, :] - near[None, :, :]) ** 2).sum(axis=2)).min()
    assert r.distance == pytest.approx(d, abs=1e-3)
    assert r.p_WCb[1] > 6.7e6  # the closest point in the file's coordinates
    # query_many places the frames the same way.
    many = b.query_many(pair, X[None], np.eye(4))
    assert many["distance"][0] == pytest.approx(r.distance, abs=1e-9)


def _rpy(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def test_send_scan_refuses_a_utm_cloud_without_the_base_pose_before_it_connects(utm_terrain):
    # The server's datagrams carry float32 in the crane's frame: a UTM scan would arrive metres off.
    path, _ = utm_terrain
    msg = cli_error("send-scan", "127.0.0.1:9", path, "--key", SOURCE / "configs/demo_keys/scanner.key", "--origin", 0, 0, 0)
    assert msg.startswith(str(path) + ": its points reach 67") and "give --base-pose" in msg
    # With the crane's base pose the cloud is near W's origin; an origin left at 0 0 0 in the
    # site's frame is then 6.7e6 m from the crane: refused, naming the option.
    base = [*(UTM_ORIGIN + [3.0, -2.0, -1.5]), 0, 0, 0.4]
    msg = cli_error("send-scan", "127.0.0.1:9", path, "--key", SOURCE / "configs/demo_keys/scanner.key", "--origin", 0, 0, 0,
                    "--base-pose", *base)
    assert msg.startswith("--origin: the scanner stands 67") and "m from the crane's base" in msg


def test_a_base_pose_places_a_utm_scan_in_the_crane_frame_as_the_command_does(tmp_path, utm_terrain):
    path, p_U = utm_terrain
    base = [*(UTM_ORIGIN + [3.0, -2.0, -1.5]), 0, 0, 0.4]
    j, cli_cloud = _scan(path, tmp_path, "--base-pose", *base, "--spacing", 0)
    options = cg.EnvironmentOptions()
    options.processing.min_spacing = 0
    options.X_FW = base
    env = cg.load_environment(str(path), options)
    assert not env.cloud.has_local_origin  # within 1000 m of the crane: no local origin needed
    assert env.report.points == j["points"] == len(p_U)
    # Independently, in double: p_W = R_UW^T (p_U - p_UB).
    R = _rpy(*base[3:])
    p_W = (p_U - np.asarray(base[:3])) @ R
    np.testing.assert_allclose(_sorted_rows(env.cloud.points_W()), _sorted_rows(p_W), rtol=0, atol=1e-5)
    np.testing.assert_allclose(_sorted_rows(cli_cloud.points_W()), _sorted_rows(p_W), rtol=0, atol=1e-5)
    np.testing.assert_allclose(options.X_FW[:3, 3], base[:3], rtol=0, atol=1e-9)


def test_pose_bounds_are_stated_and_kept():
    # Beyond the readers' ±1e8 m nothing is a measured position: refused, naming the option.
    p = run_cli("query", GRABBER, GRABBER, "--pose-a", 0, 2e8, 0, 0, 0, 0, check=False)
    assert p.returncode == 1 and "--pose-a" in p.stderr and "1e+08" in p.stderr
    p = run_cli("query", GRABBER, GRABBER, "--pose-b", 0, 0, 0, 0, 0, 2e6, check=False)
    assert p.returncode == 1 and "--pose-b" in p.stderr and "1e6 rad" in p.stderr


def test_the_same_errors(tmp_path):
    missing = tmp_path / "none.pcd"
    with pytest.raises(cg.LoadError) as info:
        cg.load_environment(str(missing))
    assert str(info.value) == cli_error("scan", "--input", missing)
    empty = tmp_path / "empty.xyz"
    empty.write_text("1e9 0 0\nnan 0 0\n")
    with pytest.raises(cg.LoadError) as info:
        cg.load_environment(str(empty))
    assert str(info.value) == cli_error("scan", "--input", empty)
    far = tmp_path / "far.xyz"
    far.write_text("0 0 0\n40000 0 0\n")  # beyond the 16 km a float keeps millimetres in
    with pytest.raises(cg.LoadError) as info:
        cg.load_environment(str(far))
    assert str(info.value) == cli_error("scan", "--input", far)
    cropped = tmp_path / "cropped.xyz"
    cropped.write_text("50 50 50\n51 50 50\n")
    processing = cg.EnvironmentProcessing()
    processing.working_area = ([-1, -1, -1], [1, 1, 1])
    with pytest.raises(cg.LoadError) as info:
        cg.load_environment(str(cropped), cg.EnvironmentOptions(processing))
    assert str(info.value) == cli_error("scan", "--input", cropped, "--area", -1, -1, -1, 1, 1, 1)
    # A unit out of range: refused before the file is read, naming the parameter and the range
    # the command gives for --units.
    cli = cli_error("scan", "--input", cropped, "--units", 5000)
    for call in (lambda: cg.EnvironmentOptions(unit_m=5000), lambda: cg.read_cloud(str(cropped), unit_m=5000)):
        with pytest.raises(cg.ArgumentError) as info:
            call()
        assert str(info.value).startswith("unit_m: '5000' is outside the valid range [1e-06, 1000]")
        assert cli.startswith("--units: '5000' is outside the valid range [1e-06, 1000]")
