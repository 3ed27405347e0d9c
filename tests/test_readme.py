"""Every ```python block of README.md runs as printed.

Each block runs in its own interpreter in an empty directory (the blocks write files such as
``modman6.urdf``). What a block says it prints is checked: the comment after a ``print(...)``
line (up to a `` (`` remark) and the ``# ...`` lines that end a block are the expected output,
compared line by line with runs of blanks (and blanks inside brackets) ignored. Blocks fenced
```py need what a test machine does not have (a SLURM cluster): they are shown, not run.
"""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def _norm(text: str) -> str:
    text = re.sub(r"\s+", " ", text.strip())
    return re.sub(r"\[\s+", "[", re.sub(r"\s+\]", "]", text))


def expected_output(block: str) -> list[str]:
    """The printed lines a block announces (module docstring)."""
    lines = block.rstrip().splitlines()
    out = []
    for ln in lines:
        m = re.match(r"\s*print\(.*\)\s+# (.*)$", ln)
        if m:
            out.append(re.sub(r"\s+\(.*\)$", "", m.group(1)))
    tail = []
    while lines and lines[-1].startswith("# "):
        tail.insert(0, lines.pop()[2:])
    return out + tail


def test_the_readme_has_the_blocks_this_test_knows():
    assert len(BLOCKS) == 4  # assembly, an experiment from Python, your own controller, invariance control
    assert "Mode.CORRECTIVE" in BLOCKS[3] and "Experiment.load" in BLOCKS[1]


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_block_runs_as_printed(index, tmp_path):
    block = BLOCKS[index]
    proc = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    printed = [_norm(ln) for ln in proc.stdout.splitlines() if ln.strip()]
    assert printed == [_norm(ln) for ln in expected_output(block)], proc.stdout
