"""examples/validate_backends.py, run end to end as a user runs it."""

import subprocess
import sys

from conftest import SOURCE


def test_validate_backends_example(tmp_path):
    plot = tmp_path / "backends.png"
    p = subprocess.run([sys.executable, str(SOURCE / "examples/validate_backends.py"), "--poses", "60", "-o", str(plot)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    rows = {line.split()[0]: line.split() for line in p.stdout.splitlines() if line and line.split()[0] in ("eobb", "eobb_refined", "brute", "fcl")}
    assert set(rows) == {"eobb", "eobb_refined", "brute", "fcl"}
    for exact in ("eobb", "eobb_refined", "brute"):
        assert float(rows[exact][2]) == 0.0 and int(rows[exact][3]) == 0
    assert int(rows["brute"][1]) > 0  # some poses are within the margin
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and plot.stat().st_size > 10000
