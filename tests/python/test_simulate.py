"""simulate(): the same summary as `craneguard simulate --json`, and the trajectory as arrays."""

import numpy as np
import pytest

import craneguard as cg
from conftest import SOURCE, cli_json

TIMING = {"query_us", "controller_us"}  # wall-clock numbers: differ between any two runs


@pytest.fixture(scope="module")
def one_goal_scenario(tmp_path_factory):
    """The paper scenario cut to its first 2.5 s (a test-sized run; the C++ tests check whole runs)."""
    text = (SOURCE / "scenarios/paper.yaml").read_text().replace("../models", str(SOURCE / "models"))
    text = text.replace("    - {tcp: [2.6, 1.9, 1.6], time_limit: 60}\n", "")
    text = text.replace("{tcp: [4.4, -0.4, 1.6], time_limit: 60}", "{tcp: [4.4, -0.4, 1.6], time_limit: 2.5}")
    assert "time_limit: 2.5" in text
    path = tmp_path_factory.mktemp("scenario") / "one_goal.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("avoidance", [True, False])
def test_summary_equals_the_command(one_goal_scenario, avoidance):
    summary, trajectory = cg.simulate(str(one_goal_scenario), avoidance=avoidance)
    cli = cli_json("simulate", one_goal_scenario, *([] if avoidance else ["--no-avoidance"]))
    assert set(summary) <= set(cli), set(summary) - set(cli)
    for key in set(summary) - TIMING:
        assert summary[key] == cli[key], key
    for key in TIMING:
        assert set(summary[key]) == set(cli[key])
    assert summary["avoidance"] == avoidance
    assert not summary["all_goals_reached"] and summary["failure"]  # the 2.5 s limit stops it on the way

    n = summary["cycles"]
    assert trajectory["t"].shape == (n,)
    assert trajectory["q"].shape[0] == n and trajectory["tcp"].shape == (n, 3)
    assert trajectory["pair_distance"].shape == (n, len(trajectory["pair_names"]))
    assert trajectory["judge_clearance"].min() == pytest.approx(summary["judge_min_clearance_m"])
    assert np.all(np.diff(trajectory["t"]) > 0)
    assert len(trajectory["environment"]) == summary["environment_points"]
    # The TCP moved towards the goal along the logged path.
    goal = cg.load_scenario(str(one_goal_scenario)).goals[0].p_WG
    distance_to_goal = np.linalg.norm(trajectory["tcp"] - goal, axis=1)
    assert distance_to_goal[-1] < distance_to_goal[0]
    assert np.sum(np.linalg.norm(np.diff(trajectory["tcp"], axis=0), axis=1)) == pytest.approx(summary["path_length_m"], rel=1e-6)


def test_options_and_scenario_objects(one_goal_scenario):
    scenario = cg.load_scenario(str(one_goal_scenario))
    scenario.controller.safety_layer = False
    summary, trajectory = cg.simulate(scenario, backend="eobb_refined", record=False)
    assert summary["backend"] == "eobb_refined" and summary["safety_layer"] is False
    assert trajectory["t"].shape == (0,)
