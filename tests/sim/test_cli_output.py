"""What ``invariance run`` prints: no PyBullet banner, sparse progress lines in a log, an aligned
summary; Parquet only on request."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from sim.cli import main

SCRIPT = Path(sys.executable).with_name("invariance")


def _invariance(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    cmd = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "sim.cli"]
    return subprocess.run(cmd + list(args), cwd=cwd, capture_output=True, text=True, env=dict(os.environ),
                          timeout=300)


def test_run_prints_no_banner_sparse_progress_and_an_aligned_table(tmp_path):
    proc = _invariance("run", "planar2_singular", "--set", "duration=0.2", "--no-plots", "--out",
                       str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "pybullet build time" not in proc.stdout + proc.stderr
    progress = [ln for ln in proc.stderr.splitlines() if ln.startswith("  [")]
    assert "  [PSD distance (k = 1)] 100%  t = 0.200 s" in "\n".join(progress)
    assert len(progress) <= 4 * 6 and "\r" not in proc.stderr  # a log, not a redrawn bar
    table = proc.stdout.splitlines()
    header, rule = table[0], table[1]
    assert header.startswith("controller") and set(rule) <= {"-", " "}
    rows = table[2:8]
    assert [r.split("  ")[0] for r in rows][:2] == ["PSD distance (k = 1)", "PSD distance (k = 0)"]
    ends = {len(r) for r in rows} | {len(header)}
    assert len(ends) == 1, table  # the last column is right-aligned: every line ends in the same column
    assert not re.search(r"\bnan\b|\binf\b", proc.stdout)


def test_importing_the_simulation_prints_nothing():
    proc = subprocess.run([sys.executable, "-c", "import sim.world; import sim.video; print('after')"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout == "after\n" and "pybullet" not in proc.stderr


def test_parquet_on_request(tmp_path, capsys):
    pytest.importorskip("pyarrow")
    argv = ["run", "planar2_singular", "--set", "duration=0.02", "--no-plots", "--quiet", "--out"]
    assert main(argv + [str(tmp_path / "csv")]) == 0
    assert not list((tmp_path / "csv").rglob("*.parquet"))
    assert main(argv + [str(tmp_path / "pq"), "--parquet"]) == 0
    assert len(list((tmp_path / "pq").rglob("timeseries.parquet"))) == 6


def test_parquet_without_pyarrow_is_one_line_before_the_run(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    out = tmp_path / "out"
    assert main(["run", "planar2_singular", "--set", "duration=0.02", "--out", str(out), "--parquet"]) == 2
    err = capsys.readouterr().err
    assert err == "invariance run: error: Parquet output needs pyarrow: pip install 'invariance[parquet]'\n"
    assert not out.exists()
