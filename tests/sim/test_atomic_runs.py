"""Runs into a folder are atomic: an interrupted or failed run leaves the previous results as they
were (byte for byte) and its own output marked incomplete; two runs never write one folder."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sim.cli import main
from sim.experiment import Experiment
from sim.run_output import OutputDirError, OutputLockedError, RunInterrupted, incomplete_dir, partial_dir

NAME = "planar2_singular"
SHORT = ["duration=0.05"]


def _cli(out: Path, *sets: str) -> list[str]:
    return ["run", NAME, "--no-plots", "--quiet", "--out", str(out), *[a for s in sets for a in ("--set", s)]]


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _leftovers(parent: Path, name: str) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{name}.") and not p.name.endswith(".lock"))


@pytest.fixture
def previous(tmp_path):
    """An earlier, complete run in tmp_path/out and its files' bytes."""
    out = tmp_path / "out"
    assert main(_cli(out, *SHORT)) == 0
    return out, _snapshot(out)


def _env() -> dict:
    root = str(Path(__file__).resolve().parents[2])
    return {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}


def _sigint_default():  # a child of a shell's background job would otherwise ignore SIGINT
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.slow  # a subprocess (about 5 s); the fast variant: test_ctrl_c_in_process_keeps_the_previous_results
def test_sigint_during_a_run_keeps_the_previous_results(previous, tmp_path):
    out, before = previous
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    err_path = tmp_path / "stderr.txt"
    with err_path.open("w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "sim.cli", *_cli(out, "duration=1000")], stdout=subprocess.PIPE,
                                stderr=err, text=True, env=_env(), preexec_fn=_sigint_default)
    partial = partial_dir(out, proc.pid)
    deadline = time.monotonic() + 120
    try:
        while not (partial / "planar2.urdf").exists():  # the simulation has begun
            assert proc.poll() is None, err_path.read_text()
            assert time.monotonic() < deadline, "the run did not start writing its partial folder"
            time.sleep(0.05)
        time.sleep(0.3)
        proc.send_signal(signal.SIGINT)
        stdout, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = err_path.read_text()
    assert proc.returncode == 130, err
    assert "Traceback" not in err + stdout
    kept = incomplete_dir(out)
    assert [ln for ln in err.splitlines() if "interrupted" in ln] == [
        f"invariance run: interrupted: partial output in {kept}"]
    assert err.splitlines()[-1].startswith("invariance run: interrupted")
    assert _snapshot(out) == before  # the previous results, byte for byte
    status = json.loads((kept / "run.json").read_text())
    assert status["status"] == "interrupted" and status["pid"] == proc.pid and "duration=1000" in status["argv"]
    assert not (kept / "metrics.json").exists()  # nothing there passes for a complete run
    assert _leftovers(tmp_path, "out") == []


def test_ctrl_c_in_process_keeps_the_previous_results(previous, monkeypatch, capsys):
    """The fast variant of the SIGINT test: KeyboardInterrupt raised inside the control loop."""
    out, before = previous
    import sim.runner

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sim.runner, "run_loop", interrupted)
    assert main(_cli(out, *SHORT)) == 130
    err = capsys.readouterr().err
    assert err.splitlines()[-1] == f"invariance run: interrupted: partial output in {incomplete_dir(out)}"
    assert "Traceback" not in err
    assert _snapshot(out) == before
    assert json.loads((incomplete_dir(out) / "run.json").read_text())["status"] == "interrupted"
    with pytest.raises(RunInterrupted) as exc:  # the API: a KeyboardInterrupt that says where
        Experiment.load(NAME, SHORT).run(out)
    assert isinstance(exc.value, KeyboardInterrupt) and exc.value.partial == incomplete_dir(out)
    assert _snapshot(out) == before


def test_an_exception_mid_run_leaves_the_old_results(previous, monkeypatch, capsys):
    out, before = previous
    from sim.recorder import Recorder

    write = Recorder.write
    calls = []

    def write_then_fail(self, *args, **kwargs):  # the first label's files are written, then it breaks
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("disk on fire")
        return write(self, *args, **kwargs)

    monkeypatch.setattr(Recorder, "write", write_then_fail)
    with pytest.raises(RuntimeError, match="disk on fire") as exc:
        Experiment.load(NAME, SHORT).run(out)
    kept = incomplete_dir(out)
    assert exc.value.partial_output == kept
    assert _snapshot(out) == before
    status = json.loads((kept / "run.json").read_text())
    assert status["status"] == "failed" and status["error"] == "RuntimeError: disk on fire"
    assert any(p.name == "timeseries.csv" for p in kept.rglob("*"))  # the new run's own files, kept apart
    assert _leftovers(out.parent, "out") == []
    # through the command line: an internal error, one line, where the partial output is
    calls.clear()
    assert main(_cli(out, *SHORT)) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.splitlines()[0].startswith("experiment ")  # the run's first line
    assert err.splitlines()[1:] == [f"invariance run: internal error: RuntimeError: disk on fire; partial output in "
                                    f"{kept} (run with --debug for the traceback)"]
    assert _snapshot(out) == before


def test_a_second_run_into_the_same_out_is_refused(previous, tmp_path, capsys):
    out, _ = previous
    seen = {}

    def progress(label, k, n, t):
        if seen:
            return
        # while this run holds out: another process, and another run in this process, are refused
        proc = subprocess.run([sys.executable, "-m", "sim.cli", *_cli(out, *SHORT)], capture_output=True, text=True,
                              env=_env(), timeout=120)
        seen["proc"] = proc
        seen["rc"] = main(_cli(out, *SHORT))
        seen["err"] = capsys.readouterr().err
        with pytest.raises(OutputLockedError):
            Experiment.load(NAME, SHORT).run(out)

    result = Experiment.load(NAME, ["duration=0.1"]).run(out, progress=progress)
    proc = seen["proc"]
    message = f"invariance run: error: another run is writing {out} (pid {os.getpid()})"
    assert proc.returncode == 2 and proc.stderr.splitlines() == [message], proc.stderr
    assert seen["rc"] == 2 and seen["err"].splitlines() == [message]
    # the first run completed and is what out holds
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    stored = json.loads((out / "metrics.json").read_text())
    assert list(stored) == list(result.metrics) and all(m["steps"] == 100 for m in stored.values())
    assert not incomplete_dir(out).exists() and _leftovers(tmp_path, "out") == []


def test_a_complete_run_replaces_the_previous_one(previous, tmp_path):
    out, before = previous
    result = Experiment.load(NAME, ["duration=0.1"]).run(out)
    after = _snapshot(out)
    assert set(after) == set(before)  # the same layout, new contents
    assert result.out == out and sorted(str(p.relative_to(out)) for p in result.files) == sorted(after)
    metrics = json.loads(after["metrics.json"])
    assert list(metrics) == list(result.metrics) and all(m["steps"] == 100 for m in metrics.values())
    assert json.loads(after["run.json"])["status"] == "complete"
    assert _leftovers(tmp_path, "out") == [] and not incomplete_dir(out).exists()


def test_a_folder_that_is_not_a_run_is_not_replaced(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    assert main(_cli(mine, *SHORT)) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "is not the output of an earlier run" in err[0]
    assert _snapshot(mine) == {"notes.txt": b"keep me"}
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(_cli(empty, *SHORT)) == 0 and (empty / "metrics.json").is_file()


def test_a_failed_move_into_place_keeps_both(previous, monkeypatch):
    """The second rename (partial -> out) fails: out is put back, the new results stay in the partial folder."""
    out, before = previous
    real_rename = os.rename

    def rename(src, dst):
        if Path(src) == partial_dir(out) and Path(dst) == out.absolute():
            raise OSError("no space left")
        return real_rename(src, dst)

    monkeypatch.setattr("sim.run_output.os.rename", rename)
    with pytest.raises(OutputDirError, match=r"is unchanged, the new results are in .*\.out\.partial-"):
        Experiment.load(NAME, ["duration=0.1"]).run(out)
    monkeypatch.undo()
    assert _snapshot(out) == before
    new = json.loads((partial_dir(out) / "metrics.json").read_text())
    assert all(m["steps"] == 100 for m in new.values())
    assert json.loads((partial_dir(out) / "run.json").read_text())["status"] == "complete"


def test_leftovers_of_a_killed_run_are_tidied(previous, monkeypatch):
    """A writer killed between its two renames left out missing and the old results in a backup;
    another killed mid-run left its partial folder: the next run puts the one back and marks the other."""
    out, before = previous
    os.rename(out, out.parent / ".out.previous-999999")
    stale = partial_dir(out, 999998)
    stale.mkdir()
    (stale / "run.json").write_text(json.dumps({"status": "running", "pid": 999998}))
    import sim.runner

    def failing(*args, **kwargs):
        raise RuntimeError("stop")

    monkeypatch.setattr(sim.runner, "run_loop", failing)
    with pytest.raises(RuntimeError):
        Experiment.load(NAME, SHORT).run(out)
    assert _snapshot(out) == before  # restored from the backup, and not touched by the failed run
    assert json.loads((incomplete_dir(out) / "run.json").read_text())["status"] == "failed"  # the latest
    assert _leftovers(out.parent, "out") == []


def test_ctrl_c_during_regress_is_one_line_and_exit_code_130(tmp_path, monkeypatch, capsys):
    import sim.runner

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sim.runner, "run_loop", interrupted)
    reg = tmp_path / "reg"
    assert main(["regress", NAME, "--set", "duration=0.05", "--out", str(reg)]) == 130
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.splitlines() == [f"[1/1] {NAME}",  # the progress line of the experiment (sim.progress)
                                f"invariance regress: interrupted: partial output in {incomplete_dir(reg / NAME)}"]
    assert not (reg / NAME).exists() and not (reg / "regression.json").exists()


def test_a_symlinked_out_writes_the_folder_it_names(previous, tmp_path):
    out, before = previous
    link = tmp_path / "latest"
    link.symlink_to(out, target_is_directory=True)
    assert main(_cli(link, "duration=0.1")) == 0
    assert link.is_symlink() and link.resolve() == out.resolve()
    assert all(m["steps"] == 100 for m in json.loads((out / "metrics.json").read_text()).values())
    assert _leftovers(tmp_path, "out") == []
