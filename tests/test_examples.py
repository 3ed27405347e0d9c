"""The scripts in examples/ run as documented (each in a subprocess, from an empty directory).

The fast variants shorten the simulations (each script's --duration); the full runs, as a user
would start them, are marked slow.
"""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(tmp_path: Path, script: str, *args: str) -> str:
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), *args], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr and "pybullet build time" not in proc.stdout + proc.stderr
    return proc.stdout


def test_every_example_is_tested():
    tested = {"assemble_your_arm.py", "constraint_on_a_moving_ball.py", "compare_controllers.py",
              "plot_a_time_series.py", "run_a_small_sweep.py"}
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_assemble_your_arm(tmp_path):
    out = _run(tmp_path, "assemble_your_arm.py", "--urdf", "arm.urdf")
    assert "00010-21114-00212-22214-00512-23211-00101  (6 joints" in out
    assert re.search(r"Pinocchio's CRBA on the exported model agrees to [0-9.]+e-1[0-9]", out)
    assert "the same M(q): True" in out and (tmp_path / "arm.urdf").read_text().startswith("<?xml")


def test_assemble_your_arm_rejects_a_misspelled_module(tmp_path):
    proc = subprocess.run([sys.executable, str(EXAMPLES / "assemble_your_arm.py"), "Base-LargA-Dummy"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and "did you mean LargeA" in proc.stderr


def test_constraint_on_a_moving_ball(tmp_path):
    out = _run(tmp_path, "constraint_on_a_moving_ball.py")  # 1.6 s simulated, about 3 s
    nominal = re.search(r"nominal PD only\s+min distance ([-+0-9.]+) m\s+collision (\w+)", out)
    inv = re.search(r"invariance control\s+min distance ([-+0-9.]+) m\s+collision (\w+)\s+corrective for ([0-9.]+) s",
                    out)
    assert nominal and inv, out
    assert nominal.group(2) == "True" and float(nominal.group(1)) < 0  # the ball hits the arm held in place
    assert inv.group(2) == "False" and float(inv.group(1)) > 0.1 and float(inv.group(3)) > 0.1  # the constraint acts


def test_compare_controllers_fast(tmp_path):
    out = _run(tmp_path, "compare_controllers.py", "--duration", "0.2")
    assert out.splitlines()[1].startswith("controller") and "velocity damper" in out and "distance CBF" in out


@pytest.mark.slow
def test_compare_controllers(tmp_path):
    out = _run(tmp_path, "compare_controllers.py")
    assert out.strip().splitlines()[-1] == "no contact: repulsive + PSD"


def test_plot_a_time_series_fast(tmp_path):
    out = _run(tmp_path, "plot_a_time_series.py", "--duration", "0.3", "--out", "d.png")
    assert "repulsive only   300 rows" in out and (tmp_path / "d.png").stat().st_size > 10_000


@pytest.mark.slow
def test_plot_a_time_series(tmp_path):
    out = _run(tmp_path, "plot_a_time_series.py")
    assert "repulsive only   3000 rows; closest -0.058 m" in out
    assert "repulsive + PSD  3000 rows; closest +0.079 m" in out
    assert (tmp_path / "distance.png").exists()


def _sweep_lines(out: str) -> dict[str, tuple[int, int]]:
    found = re.findall(r"^(.+?)\s+(\d+) / (\d+) collisions  95 % CI \[([0-9.]+), ([0-9.]+)\]", out, flags=re.M)
    return {label: (int(c), int(n)) for label, c, n, lo, hi in found}


def test_run_a_small_sweep_fast(tmp_path):
    out = _run(tmp_path, "run_a_small_sweep.py", "--scenarios", "1", "--workers", "0", "--duration", "0.2",
               "--out", "s")
    counts = _sweep_lines(out)
    assert len(counts) == 7 and all(n == 1 for _, n in counts.values()), out
    assert (tmp_path / "s" / "results.csv").read_text().count("\n") == 1 + 7  # header + a row per controller
    assert (tmp_path / "s" / "summary.md").exists()


@pytest.mark.slow
def test_run_a_small_sweep(tmp_path):
    out = _run(tmp_path, "run_a_small_sweep.py", "--out", "s")  # 4 scenarios on 2 local Dask workers
    counts = _sweep_lines(out)
    assert len(counts) == 7 and all(n <= 4 for _, n in counts.values()), out
    assert out.startswith("smoke: 4 scenarios run")
