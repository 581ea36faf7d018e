"""The collision world and the controller, updated from numpy joint vectors, against the C++ world
and controller of the same scenario (tests/python/reference.cc)."""

import numpy as np
import pytest

import craneguard as cg
from conftest import PAPER, reference


def _nan_to_none(rows):
    return [None if not np.all(np.isfinite(r)) else list(r) for r in rows]


@pytest.fixture(scope="module")
def joint_vectors(robot, paper_scenario):
    """The start and three configurations towards and over the obstacle."""
    q0 = cg.scenario_start_configuration(paper_scenario, robot)
    slew = robot.position_names.index(robot.actuated_names[0])
    qs = [q0]
    for ds in (-0.3, -0.55, -0.8):
        q = q0.copy()
        q[slew] += ds
        qs.append(q)
    return qs


def test_world_and_controller_equal_the_cpp_ones(robot, paper_scenario, paper_world, joint_vectors):
    world = paper_world
    controller = cg.ApfController(world.model, paper_scenario.controller)
    goal = paper_scenario.goals[0].p_WG
    ref = reference(PAPER, goal, joint_vectors)
    assert world.pair_names == ref["pairs"]
    within = 0
    for q, expected in zip(joint_vectors, ref["updates"]):
        report = world.update(q)
        assert report.status == "ok" and expected["status"] == 0
        P = len(world.pair_names)
        assert report.distance.shape == (P,) and report.p_WCa.shape == (P, 3)
        assert list(report.pair_status) == expected["pair_status"]
        distance = [None if np.isinf(d) else d for d in report.distance]
        for mine, theirs in zip(distance, expected["distance"]):
            assert (mine is None) == (theirs is None)
            if mine is not None:
                assert abs(mine - theirs) <= 1e-12
        # The certified bound and its terms, as the C++ world gives them.
        assert list(report.clearance_terms) == expected["clearance_terms"]
        for mine, theirs in zip(report.clearance_lower_bound_m, expected["clearance_lower_bound_m"]):
            assert theirs is not None and abs(mine - theirs) <= 1e-12
        for i, r in enumerate(world.results):
            assert r.clearance_lower_bound_m == report.clearance_lower_bound_m[i]
            assert r.clearance_terms == report.clearance_terms[i]
            assert r.clearance_lower_bound_m < r.distance  # a real bound: the terms are > 0
            # Every link pair subtracts the link's covering radius; environment pairs the scan's terms.
            assert r.clearance_terms & cg.TERM_COVERING_A
            if world.pair_names[i].endswith("/environment"):
                assert "env_spacing" in r.clearance_terms_names and "env_noise" in r.clearance_terms_names
            else:
                assert r.clearance_terms & cg.TERM_COVERING_B
        assert report.min_clearance_lower_bound_m == pytest.approx(min(report.clearance_lower_bound_m), abs=0)
        for mine, theirs in zip(_nan_to_none(report.p_WCa), expected["p_WCa"]):
            assert (mine is None) == (theirs is None)
            if mine is not None:
                np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-12)
        np.testing.assert_allclose(world.link_poses.reshape(-1, 16), np.array(expected["X_WL"]), rtol=0, atol=1e-12)
        poses = cg.forward_kinematics(robot, q)  # the kinematics alone, on a separately loaded model
        np.testing.assert_allclose(poses.reshape(-1, 16), np.array(expected["X_WL"]), rtol=0, atol=1e-12)
        np.testing.assert_array_equal(cg.tcp_position(robot, q), poses[robot.find_link(robot.tcp_link), :3, 3])
        np.testing.assert_array_equal(world.tcp_position, cg.tcp_position(robot, q))
        q_dot, info = controller.step(world, q, goal)
        np.testing.assert_allclose(q_dot, expected["q_dot"], rtol=0, atol=1e-12)
        assert q_dot.shape == (robot.num_actuated,)
        within += int(np.isfinite(report.min_distance))
        assert report.min_distance == world.min_distance()
    assert within >= 1  # at least one configuration brings a link within its margin


def test_named_results_match_the_arrays(paper_world, joint_vectors):
    report = paper_world.update(joint_vectors[-1])
    for i, name in enumerate(paper_world.pair_names):
        r = paper_world.result(name)
        assert r.status == paper_world.result(i).status == cg.DistanceStatus(int(report.pair_status[i]))
        assert r.distance == report.distance[i] or (np.isinf(r.distance) and np.isinf(report.distance[i]))
        assert paper_world.pairs[i].name == name and paper_world.pairs[i].margin == report.margin[i]
    assert "grabber/environment" in paper_world.pair_names
    assert len(paper_world.link_cloud("grabber").cloud) == 1000
    with pytest.raises(cg.ArgumentError, match="pair 'nope/environment'"):
        paper_world.result("nope/environment")


def test_world_from_parts_equals_world_from_scenario(robot, paper_scenario, paper_world, joint_vectors):
    env = cg.scenario_environment(paper_scenario)
    backend = cg.create_backend(paper_scenario.distance)
    world = cg.CollisionWorld(robot, paper_scenario.collision, env, backend)
    with pytest.raises(cg.ArgumentError, match="belongs to a CollisionWorld"):
        backend.add_object(np.zeros((3, 3)))
    for q in joint_vectors:
        a, b = world.update(q), paper_world.update(q)
        np.testing.assert_array_equal(a.distance, b.distance)
        np.testing.assert_array_equal(a.pair_status, b.pair_status)


def test_bad_joint_vectors_raise(paper_world, robot):
    with pytest.raises(cg.ArgumentError, match=f"q: expected {robot.num_positions} joint positions"):
        paper_world.update(np.zeros(robot.num_positions + 1))
    q = np.zeros(robot.num_positions)
    q[1] = np.inf
    with pytest.raises(cg.ArgumentError, match="finite"):
        paper_world.update(q)


def test_controller_stop_ramp_reaches_zero(robot, paper_scenario, paper_world, joint_vectors):
    controller = cg.ApfController(robot, paper_scenario.controller)
    paper_world.update(joint_vectors[0])
    q_dot, _ = controller.step(paper_world, joint_vectors[0], paper_scenario.goals[0].p_WG)
    assert np.linalg.norm(q_dot) > 0
    cycles = int(round(paper_scenario.controller.stop_ramp_time / paper_scenario.controller.control_period))
    previous = np.abs(q_dot)
    for _ in range(cycles + 2):
        q_dot, stopped = controller.stop_step()
        assert np.all(np.abs(q_dot) <= previous + 1e-15)
        previous = np.abs(q_dot)
    assert stopped and np.all(q_dot == 0)


def test_crane_sim_follows_a_command(robot, paper_scenario):
    q0 = cg.scenario_start_configuration(paper_scenario, robot)
    sim = cg.CraneSim(robot, q0, paper_scenario.actuators)
    u = np.zeros(robot.num_actuated)
    u[0] = 0.1  # slew
    sim.advance(u, 1.0)
    slew = robot.position_names.index(robot.actuated_names[0])
    assert sim.time == pytest.approx(1.0)
    assert 0.0 < sim.q[slew] - q0[slew] < 0.1
    with pytest.raises(cg.ArgumentError, match="u: expected"):
        sim.advance(np.zeros(robot.num_actuated + 1), 0.1)


def test_every_library_status_and_field_is_exposed(paper_world, joint_vectors):
    names = {s.name for s in cg.DistanceStatus.__members__.values()}
    assert {"within_margin", "beyond_margin", "invalid_input", "empty_object", "error"} <= names
    report = paper_world.update(joint_vectors[-1])
    for i, r in enumerate(paper_world.results):
        assert r.status_name == r.status.name
    bounds = [r.clearance_lower_bound_m for r in paper_world.results]
    np.testing.assert_array_equal(report.clearance_lower_bound_m, bounds)
    bound = paper_world.environment.clearance_bound
    terms = paper_world.environment.bound_terms_m
    assert bound.radius_m == pytest.approx(terms["spacing_m"] + terms["voxel_m"] + terms["noise_m"], abs=1e-15)
    assert bound.terms_names == "env_spacing,env_noise"  # the paper's scan: thinned, with its scanner's noise
