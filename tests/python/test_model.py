"""Robot models, kinematics and sampling against `craneguard model-info` (forward kinematics against the
C++ world: test_world.py)."""

import math

import numpy as np
import pytest

import craneguard as cg
from conftest import CRANE, cli_json, third_party


def _none_if_inf(v):
    return None if math.isinf(v) else v


def test_robot_matches_model_info(robot):
    j = cli_json("model-info", CRANE)
    assert robot.name == j["name"]
    assert robot.num_positions == j["num_positions"] and robot.num_actuated == j["num_actuated"]
    assert robot.tcp_link == j["tcp_link"] and robot.root_link == j["root_link"]
    assert [jt.name for jt in robot.joints] == [jt["name"] for jt in j["joints"]]
    for mine, theirs in zip(robot.joints, j["joints"]):
        assert mine.type == theirs["type"] and mine.passive == theirs["passive"] and mine.q_index == theirs["q_index"]
        assert _none_if_inf(mine.lower) == theirs["lower"] and _none_if_inf(mine.upper) == theirs["upper"]
        assert robot.links[mine.parent_link].name == theirs["parent"]
        assert list(mine.axis_J) == theirs["axis"]
    for mine, theirs in zip(robot.links, j["links"]):
        assert mine.name == theirs["name"]
        assert len(mine.collision_mesh.triangles) == theirs["triangles"]
        if theirs["triangles"]:
            assert mine.collision_mesh.area() == theirs["area_m2"]
    lo, hi = robot.lower_limits, robot.upper_limits
    assert lo.shape == (robot.num_positions,) and np.all(lo <= hi)
    assert len(robot.position_names) == robot.num_positions and len(robot.actuated_names) == robot.num_actuated


def test_package_paths_load_a_third_party_robot():
    root = third_party("robots/ur5/example-robot-data")
    urdf = root / "robots/ur_description/urdf/ur5_robot.urdf"
    ur5 = cg.load_robot(str(urdf), package_paths=[str(root)])
    assert ur5.num_actuated == 6
    j = cli_json("model-info", urdf, "--package-path", root)
    assert [l.name for l in ur5.links] == [l["name"] for l in j["links"]]


def test_tcp_jacobian_is_the_derivative_of_the_tcp(robot, paper_scenario):
    q = cg.scenario_start_configuration(paper_scenario, robot)
    J = cg.tcp_jacobian(robot, q)
    assert J.shape == (3, robot.num_actuated)
    h = 1e-6
    for name in robot.actuated_names:
        i = robot.position_names.index(name)
        dq = np.zeros_like(q)
        dq[i] = h
        numeric = (cg.tcp_position(robot, q + dq) - cg.tcp_position(robot, q - dq)) / (2 * h)
        k = robot.actuated_names.index(name)
        np.testing.assert_allclose(J[:, k], numeric, atol=1e-6)


def test_root_pose_moves_every_link(robot):
    q = np.zeros(robot.num_positions)
    X_WR = np.eye(4)
    X_WR[:3, 3] = [1.0, -2.0, 0.5]
    moved = cg.forward_kinematics(robot, q, X_WR=X_WR)
    still = cg.forward_kinematics(robot, q)
    np.testing.assert_allclose(moved[:, :3, 3] - still[:, :3, 3], np.tile([1.0, -2.0, 0.5], (robot.num_links, 1)), atol=1e-12)


def test_bad_joint_vectors_raise(robot):
    with pytest.raises(cg.ArgumentError, match=f"q: expected {robot.num_positions} joint positions, got 2"):
        cg.forward_kinematics(robot, [0.0, 0.0])
    q = np.zeros(robot.num_positions)
    q[0] = np.nan
    with pytest.raises(cg.ArgumentError, match="finite"):
        cg.forward_kinematics(robot, q)


def test_sample_surface_is_seeded(robot):
    mesh = robot.link("grabber").collision_mesh
    a = cg.sample_surface(mesh, num_points=200, seed=7, covering_tolerance_m=1e-3)
    b = cg.sample_surface(mesh, num_points=200, seed=7, covering_tolerance_m=1e-3)
    c = cg.sample_surface(mesh, num_points=200, seed=8, covering_tolerance_m=1e-3)
    np.testing.assert_array_equal(a.cloud.points, b.cloud.points)
    assert not np.array_equal(a.cloud.points, c.cloud.points)
    assert a.surface_area_m2 == pytest.approx(mesh.area())
    with pytest.raises(cg.ArgumentError):
        cg.sample_surface(mesh, num_points=0)
