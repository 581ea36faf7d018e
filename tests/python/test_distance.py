"""Backends by name and pair queries: the same distances and closest points as `craneguard query`."""

import numpy as np
import pytest

import craneguard as cg
from conftest import SOURCE, cli_json, run_cli

GRABBER = SOURCE / "models/hiab_xs033/meshes/grabber.stl"
POSES = [  # x y z roll pitch yaw of the grabber: near, touching and far from the paper's obstacle
    (3.3, -0.9, 1.2, 0.0, 0.0, 0.0),
    (3.6, -0.2, 1.1, 0.3, -0.2, 1.0),
    (3.9, 0.3, 0.9, 0.0, 0.5, 0.0),
    (0.0, 0.0, 8.0, 0.0, 0.0, 0.0),
]


@pytest.fixture(scope="module")
def environment_ply(tmp_path_factory):
    """The paper scene's filtered scan, written once by `craneguard scan`."""
    path = tmp_path_factory.mktemp("env") / "env.ply"
    run_cli("scan", SOURCE / "models/scenes/paper.yaml", "-o", path)
    return path


def test_backend_names_include_the_bundled_plugins():
    names = cg.backend_names()
    for n in ("eobb", "eobb_refined", "brute", "fcl"):
        assert n in names
        assert cg.backend_description(n)
    assert cg.plugin_load_errors() == []


@pytest.mark.parametrize("backend", ["eobb", "eobb_refined", "brute", "fcl"])
def test_query_equals_the_command(environment_ply, backend):
    b = cg.create_backend({"backend": backend, "margin": 0.3})
    a = b.add_object(cg.load_object_file(str(GRABBER)))
    e = b.add_object(cg.load_object_file(str(environment_ply)))
    pair = b.add_pair(a, e)
    within = 0
    for pose in POSES:
        r = b.query(pair, pose, np.eye(4))
        j = cli_json("query", "--backend", backend, GRABBER, environment_ply, "--pose-a", *pose, "--repeat", 1)
        assert r.status_name == j["status"]
        # The certified bound: the grabber's proven covering radius (a PLY states no spacing or noise).
        assert r.clearance_terms_names == j["clearance_terms"] == "covering_a"
        assert abs(r.clearance_lower_bound_m - j["clearance_lower_bound_m"]) <= 1e-12
        assert r.clearance_lower_bound_m == pytest.approx((min(r.distance, 0.3)) - j["bound_a_m"], abs=1e-12)
        if j["distance_m"] is None:
            assert r.distance == np.inf
            continue
        within += r.within_margin
        assert abs(r.distance - j["distance_m"]) <= 1e-12
        np.testing.assert_allclose(r.p_WCa, j["p_A_W"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(r.p_WCb, j["p_B_W"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(r.nhat_BA_W, j["nhat_BA_W"], rtol=0, atol=1e-12)
        assert (r.index_a, r.index_b) == (j["index_a"], j["index_b"])
        assert (r.examined_a, r.examined_b) == (j["examined_a"], j["examined_b"])
    assert within >= 2  # the poses do reach into the margin


def test_point_backends_agree_with_brute_force(environment_ply):
    env = cg.read_cloud(str(environment_ply))
    grabber = cg.load_object_file(str(GRABBER))
    results = {}
    rng = np.random.default_rng(5)
    poses = np.tile(np.eye(4), (64, 1, 1))
    poses[:, :3, 3] = env.points[rng.integers(0, len(env), 64)] + rng.normal(0, 0.3, (64, 3))
    for name in ("eobb", "eobb_refined", "brute"):
        b = cg.create_backend(name)
        pair = b.add_pair(b.add_object(grabber), b.add_object(env))
        results[name] = b.query_many(pair, poses, np.eye(4))
        one = b.query(pair, poses[7], np.eye(4))
        assert one.distance == results[name]["distance"][7] or (np.isinf(one.distance) and np.isinf(results[name]["distance"][7]))
    truth = results["brute"]
    near = truth["status"] == int(cg.DistanceStatus.within_margin)
    assert near.sum() >= 8
    for name in ("eobb", "eobb_refined"):
        np.testing.assert_array_equal(results[name]["status"], truth["status"])
        np.testing.assert_array_equal(results[name]["distance"][near], truth["distance"][near])


def test_pose_forms_are_equivalent(environment_ply):
    b = cg.create_backend("brute")
    pair = b.add_pair(b.add_object(cg.load_object_file(str(GRABBER))), b.add_object(cg.read_cloud(str(environment_ply))))
    xyz, rpy = (3.6, -0.2, 1.1), (0.3, -0.2, 1.0)
    r6 = b.query(pair, xyz + rpy, np.eye(4))
    r2 = b.query(pair, (xyz, rpy), ((0, 0, 0), (0, 0, 0)))
    # 4×4 built with the URDF convention R = Rz(yaw) Ry(pitch) Rx(roll).
    cr, sr, cp, sp, cy, sy = np.cos(rpy[0]), np.sin(rpy[0]), np.cos(rpy[1]), np.sin(rpy[1]), np.cos(rpy[2]), np.sin(rpy[2])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    X = np.eye(4)
    X[:3, :3] = Rz @ Ry @ Rx
    X[:3, 3] = xyz
    r4 = b.query(pair, X, np.eye(4))
    assert r6.distance == r2.distance
    assert abs(r4.distance - r6.distance) <= 1e-12


def test_configs_from_yaml_dict_and_file_are_the_same(tmp_path):
    yaml = "distance: {backend: eobb, margin: 0.25, delta_x: 0.3}"
    (tmp_path / "c.yaml").write_text(yaml + "\n")
    for config in (cg.BackendConfig(yaml), cg.BackendConfig({"backend": "eobb", "margin": 0.25, "delta_x": 0.3}),
                   cg.load_backend_config(str(tmp_path / "c.yaml"))):
        assert config.backend == "eobb" and config.margin == 0.25 and config.options == {"delta_x": "0.3"}
        assert cg.create_backend(config).margin == 0.25
    assert cg.BackendConfig().backend == "eobb" and cg.BackendConfig().margin == 0.3


def test_invalid_input_and_unknown_ids():
    b = cg.create_backend("brute")
    pts = np.random.default_rng(0).normal(size=(50, 3))
    pair = b.add_pair(b.add_object(pts), b.add_object(pts + 5))
    bad = np.eye(4)
    bad[0, 3] = np.nan
    assert b.query(pair, bad, np.eye(4)).status == cg.DistanceStatus.invalid_input
    assert b.query(pair, np.eye(4), np.eye(4), margin=-1).status == cg.DistanceStatus.invalid_input
    with pytest.raises(cg.ArgumentError):
        b.add_pair(0, 7)
    with pytest.raises(cg.ArgumentError, match="pair id 3"):
        b.query(3, np.eye(4), np.eye(4))
    with pytest.raises(cg.ArgumentError, match="pose_a: the rotation block is not orthonormal"):
        b.query(pair, np.diag([2.0, 1, 1, 1]), np.eye(4))
    with pytest.raises(cg.ArgumentError, match="pose_b: expected a 4×4 matrix"):
        b.query(pair, np.eye(4), np.eye(3))


def test_query_many_checks_its_arrays():
    b = cg.create_backend("brute")
    pts = np.random.default_rng(0).normal(size=(50, 3))
    pair = b.add_pair(b.add_object(pts), b.add_object(pts + 5))
    with pytest.raises(cg.ArgumentError, match="poses_a: expected a \\(K, 4, 4\\)"):
        b.query_many(pair, np.zeros((3, 4)), np.eye(4))
    with pytest.raises(cg.ArgumentError, match="poses_b: expected one 4×4 pose or a \\(K, 4, 4\\)"):
        b.query_many(pair, np.tile(np.eye(4), (3, 1, 1)), np.tile(np.eye(4), (2, 1, 1)))
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[1, 0, 0] = 3.0
    with pytest.raises(cg.ArgumentError, match="poses_a\\[i\\]: the rotation block"):
        b.query_many(pair, poses, np.eye(4))
    poses[1] = np.eye(4)
    poses[2, 0, 3] = np.nan
    out = b.query_many(pair, poses, np.eye(4), margin=20)
    assert list(out["status"]) == [int(cg.DistanceStatus.within_margin)] * 2 + [int(cg.DistanceStatus.invalid_input)]
    assert out["distance"][0] == b.query(pair, np.eye(4), np.eye(4), margin=20).distance
