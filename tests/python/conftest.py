"""Shared fixtures of the Python tests: where the sources, the command and the C++ reference are,
and the objects that take a while to build (the crane, the paper scenario's world)."""

import json
import os
import subprocess
from pathlib import Path

import pytest

import craneguard as cg

SOURCE = Path(os.environ.get("CRANEGUARD_SOURCE_DIR", Path(__file__).resolve().parents[2]))
CLI = os.environ.get("CRANEGUARD_CLI", str(SOURCE / "build/release/src/tools/craneguard"))
REFERENCE = os.environ.get("CRANEGUARD_REFERENCE", str(SOURCE / "build/release/tests/python/python_reference"))
CRANE = SOURCE / "models/hiab_xs033/crane.urdf"
PAPER = SOURCE / "scenarios/paper.yaml"
# Third-party files, by path (never copied into the project); tests that need them skip without.
TESTDATA = next((p for p in (SOURCE.parent / "shared/testdata", SOURCE.parent.parent / "shared/testdata") if p.is_dir()),
                SOURCE.parent / "shared/testdata")


def third_party(relative):
    """A third-party test file, or a skip naming it when the folder is absent."""
    path = TESTDATA / relative
    if not path.exists():
        pytest.skip(f"{path} is absent (third-party test data)")
    return path


def run_cli(*args, check=True):
    """Runs the craneguard command; returns the CompletedProcess (text)."""
    p = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"craneguard {' '.join(map(str, args))} failed: {p.stderr}")
    return p


def cli_json(*args):
    """The JSON object a `craneguard ... --json` command prints."""
    return json.loads(run_cli(*args, "--json").stdout)


def cli_error(*args):
    """The message after 'craneguard: error: ' of a command that must fail with exit status 1."""
    p = run_cli(*args, check=False)
    assert p.returncode == 1, p
    line = p.stderr.strip().splitlines()[-1]
    assert line.startswith("craneguard: error: "), line
    return line[len("craneguard: error: "):]


def reference(scenario, goal, qs):
    """The C++ world's and controller's answers for each joint vector (tests/python/reference.cc)."""
    args = [REFERENCE, str(scenario), *map(repr, map(float, goal))]
    for i, q in enumerate(qs):
        if i:
            args.append("--")
        args += [repr(float(v)) for v in q]
    p = subprocess.run(args, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


@pytest.fixture(scope="session")
def robot():
    return cg.load_robot(str(CRANE))


@pytest.fixture(scope="session")
def paper_scenario():
    return cg.load_scenario(str(PAPER))


@pytest.fixture(scope="session")
def paper_world():
    """The paper scenario's world (it scans the scene once)."""
    return cg.CollisionWorld.from_scenario(str(PAPER))
