"""Point clouds, meshes, files and OctoMaps: numpy round trips, zero-copy views, and the same
numbers as the command for the same files."""

import numpy as np
import pytest

import craneguard as cg
from conftest import CRANE, cli_json, run_cli, third_party


def test_cloud_from_numpy_round_trip_and_zero_copy_view():
    rng = np.random.default_rng(3)
    xyz = rng.normal(size=(1000, 3)).astype(np.float32)
    cloud = cg.PointCloud(xyz)
    assert len(cloud) == 1000
    view = cloud.points
    assert view.shape == (1000, 3) and view.dtype == np.float32
    np.testing.assert_array_equal(view, xyz)
    # The view and the buffer protocol both show the cloud's own memory, not a copy.
    assert np.shares_memory(view, np.asarray(cloud))
    assert not np.shares_memory(view, xyz)
    assert not view.flags.writeable
    with pytest.raises(ValueError):
        view[0, 0] = 1.0
    # The view keeps the cloud alive after the last reference to it is gone.
    view2 = cg.PointCloud(xyz).points
    np.testing.assert_array_equal(view2, xyz)


def test_cloud_accepts_other_dtypes_and_layouts():
    xyz = np.arange(30, dtype=np.float64).reshape(10, 3)
    np.testing.assert_array_equal(cg.PointCloud(xyz).points, xyz.astype(np.float32))
    fortran = np.asfortranarray(xyz)
    np.testing.assert_array_equal(cg.PointCloud(fortran).points, xyz.astype(np.float32))
    np.testing.assert_array_equal(cg.PointCloud(xyz.tolist()).points, xyz.astype(np.float32))
    assert len(cg.PointCloud(np.zeros((0, 3)))) == 0


@pytest.mark.parametrize("bad", [np.zeros((10, 2)), np.zeros(9), np.zeros((2, 3, 3)), "points"])
def test_cloud_rejects_wrong_shapes(bad):
    with pytest.raises(cg.ArgumentError, match="points: expected an \\(N, 3\\) array"):
        cg.PointCloud(bad)


@pytest.mark.parametrize("ascii", [False, True])
def test_ply_write_read_round_trip(tmp_path, ascii):
    xyz = np.random.default_rng(1).uniform(-5, 5, size=(777, 3)).astype(np.float32)
    path = tmp_path / "c.ply"
    cg.write_ply(str(path), xyz, ascii=ascii)
    back, report = cg.read_cloud_report(str(path))
    assert report.points_in_file == 777 and report.dropped_non_finite == 0
    assert report.format.startswith("ply ascii" if ascii else "ply binary")
    if ascii:
        np.testing.assert_allclose(back.points, xyz, rtol=0, atol=1e-5)
    else:
        np.testing.assert_array_equal(back.points, xyz)


@pytest.mark.parametrize("ascii", [False, True])
def test_pcd_write_read_round_trip(tmp_path, ascii):
    xyz = np.random.default_rng(2).uniform(-5, 5, size=(613, 3)).astype(np.float32)
    path = tmp_path / "c.pcd"
    cg.write_pcd(str(path), xyz, ascii=ascii)
    back, report = cg.read_cloud_report(str(path))
    assert report.points_in_file == 613 and report.format == ("pcd ascii" if ascii else "pcd binary")
    if ascii:
        np.testing.assert_allclose(back.points, xyz, rtol=0, atol=1e-5)
    else:
        np.testing.assert_array_equal(back.points, xyz)


def test_pcd_files_match_the_command(tmp_path):
    """A real binary_compressed PCD and an organized one with NaNs, read here and by `craneguard query`."""
    milk = third_party("scans/pcl/milk.pcd")
    organized = third_party("scans/pcl/table_scene_mug_stereo_textured.pcd")
    cloud, report = cg.read_cloud_report(str(milk))
    assert report.format == "pcd binary_compressed" and len(cloud) == 13704
    cloud2, report2 = cg.read_cloud_report(str(organized))
    assert report2.points_in_file == 640 * 480 and report2.dropped_non_finite > 0
    assert len(cloud2) == report2.points_in_file - report2.dropped_non_finite
    assert np.isfinite(cloud2.points).all()
    cube = third_party("scans/pcl/cube.ply")
    for path, cloud_here in ((milk, cloud), (organized, cloud2)):
        j = cli_json("query", "--backend", "brute", path, cube, "--pose-b", 0.5, 0, 0, 0, 0, 0.3, "--margin", 5, "--repeat", 1)
        assert j["points_a"] == len(cloud_here)
        b = cg.create_backend({"backend": "brute", "margin": 5})
        pair = b.add_pair(b.add_object(cloud_here), b.add_object(cg.read_cloud(str(cube))))
        r = b.query(pair, np.eye(4), (0.5, 0, 0, 0, 0, 0.3))
        assert abs(r.distance - j["distance_m"]) <= 1e-12 and (r.index_a, r.index_b) == (j["index_a"], j["index_b"])


def test_sample_robot_equals_the_command(tmp_path, robot):
    out = tmp_path / "samples"
    run_cli("sample", CRANE, "-n", 300, "-o", out)
    clouds = cg.sample_robot(robot, num_points=300)
    assert clouds
    for link in clouds:
        assert len(link.cloud) == 300 and link.surface.covering_radius_m > 0
        from_cli = cg.read_cloud(str(out / f"{link.link_name}.ply"))
        np.testing.assert_array_equal(link.cloud.points, from_cli.points)


def test_mesh_views_and_stl_round_trip(tmp_path):
    box = cg.box_mesh([1.0, 2.0, 3.0])
    assert box.vertices.shape[1] == 3 and box.triangles.shape[1] == 3
    assert box.area() == pytest.approx(2 * (1 * 2 + 2 * 3 + 1 * 3))
    lo, hi = box.bounds()
    np.testing.assert_allclose(lo, [-0.5, -1, -1.5])
    np.testing.assert_allclose(hi, [0.5, 1, 1.5])
    cg.write_stl(str(tmp_path / "box.stl"), box)
    back = cg.load_mesh(str(tmp_path / "box.stl"))
    assert back.area() == pytest.approx(box.area(), rel=1e-6)
    again = cg.TriangleMesh(box.vertices, box.triangles)
    np.testing.assert_array_equal(again.vertices, box.vertices)
    with pytest.raises(cg.ArgumentError, match="triangles: vertex indices"):
        cg.TriangleMesh(box.vertices, box.triangles + 100)


@pytest.mark.parametrize("ext", ["bt", "ot"])
def test_octomap_round_trip(tmp_path, ext):
    xyz = np.array([[x * 0.1, y * 0.1, 0.05] for x in range(20) for y in range(10)], dtype=np.float32)
    tree = cg.octomap_from_points(xyz, 0.1)
    assert tree.resolution == pytest.approx(0.1)
    path = tmp_path / f"map.{ext}"
    tree.save(str(path))
    back = cg.load_octomap(str(path))
    lo, hi = [-10, -10, -10], [10, 10, 10]
    a = tree.occupied_voxel_centres(lo, hi).points
    b = back.occupied_voxel_centres(lo, hi).points
    assert len(a) > 0
    np.testing.assert_array_equal(np.sort(a, axis=0), np.sort(b, axis=0))
    assert back.cell_at([0.05, 0.05, 0.05]) == "occupied"
    assert back.cell_at([0.05, 0.05, 3.0]) == "unknown"
    # The command reads the same map into the same occupied voxel centres.
    j = cli_json("query", "--backend", "brute", path, path, "--repeat", 1)
    assert j["points_a"] == len(b) and j["distance_m"] == 0.0


@pytest.mark.parametrize("ext", ["ply", "pcd"])
def test_georeferenced_cloud_keeps_millimetres_through_read_and_write(tmp_path, ext):
    # UTM-sized coordinates: float32 alone would keep only ~0.5 m of them.
    rng = np.random.default_rng(11)
    p_W = np.array([512345.6789, 6712345.4321, 87.25]) + rng.uniform(-50, 50, size=(500, 3))
    src = tmp_path / "utm.xyz"
    np.savetxt(src, p_W, fmt="%.4f")
    cloud = cg.read_cloud(str(src))
    assert cloud.has_local_origin
    X = cloud.X_W_local
    assert X.shape == (4, 4) and np.abs(X[:3, 3]).max() > 1e5
    np.testing.assert_allclose(cloud.points_W(), np.loadtxt(src), rtol=0, atol=1e-3)
    # The writers put world coordinates in double, so the file stands alone and reads back the same.
    out = tmp_path / f"utm.{ext}"
    getattr(cg, f"write_{ext}")(str(out), cloud)
    again = cg.read_cloud(str(out))
    np.testing.assert_allclose(again.points_W(), cloud.points_W(), rtol=0, atol=1e-6)
    # A unit option scales world coordinates, origin included.
    mm = cg.read_cloud(str(src), unit_m=0.001)
    np.testing.assert_allclose(mm.points_W(), np.loadtxt(src) * 0.001, rtol=0, atol=1e-6)
