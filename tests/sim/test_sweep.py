"""Scenario sweeps (sim.sweep_*, invariance sweep): schema errors, pure scenarios, the table, resume,
error rows, export, the report's statistics, Dask execution (slow: local clusters), the CLI."""
from __future__ import annotations

import json
import socket
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from modules.config_paths import list_configs, shipped_configs
from sim import sweep_run
from sim.cli import main
from sim.experiment import Experiment
from sim.experiment_config import validate_experiment
from sim.sweep_config import SweepConfigError, load_sweep
from sim.sweep_report import compare, summarize, wilson
from sim.sweep_run import SweepError, export_scenario, run_sweep
from sim.sweep_scenarios import scenario
from sim.sweep_table import COLUMNS, RESULTS, read_rows

TINY = """\
name: tiny
seed: 3
scenarios: 4
base:
  duration: 0.12
  after_arrival: 0.1
  control_points:
    - {name: cp3, link: 3}
    - {name: cp5, link: 5}
    - {name: tool, frame: tool}
  controller_defaults:
    weight: kinematic
    mu_threshold: 0.2
    lam_tar: 0.5
  controllers:
    - {label: repulsive only, potential: null}
    - {label: velocity damper, type: velocity_damper}
axes:
  robots: [indy7]
  approach:
    distance: [0.3, 0.4]
    speed: [1.0, 1.5]
"""


def _write(tmp_path: Path, text: str, name: str = "tiny.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.fixture
def tiny(tmp_path):
    return load_sweep(_write(tmp_path, TINY))


def _outcome(rows):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


# ----------------------------------------------------------------------------- statistics
def test_wilson_interval_matches_known_values():
    # Wilson (1927) score intervals, z = 1.96: textbook values (e.g. Newcombe 1998, Table I)
    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert wilson(81, 263) == pytest.approx((0.2553, 0.3662), abs=1e-4)
    lo, hi = wilson(0, 0)
    assert lo != lo and hi != hi  # nan: no data


def _rows(outcomes: dict[int, list[bool]], labels=("a", "b")):
    rows = []
    for k, cols in outcomes.items():
        for label, hit in zip(labels, cols):
            rows.append({"scenario": k, "controller": label, "robot": "indy7", "approach": "point", "speed": 1.0,
                         "speed_band": ">=0.7", "collision": hit, "min_distance": -0.01 if hit else 0.05,
                         "initial_distance": 0.3, "duration": 0.5, "wall_time": 0.1})
    return rows


def test_summary_counts_avoidable_apart_and_compare_flags_a_significant_change(tmp_path):
    text = TINY.replace("{label: repulsive only, potential: null}", "{label: a, type: distance_cbf}")
    sweep = load_sweep(_write(tmp_path, text.replace("{label: velocity damper,", "{label: b,")))
    assert sweep.spec.labels() == ["a", "b"]
    base = summarize(sweep, _rows({k: [False, k < 2] for k in range(12)}))
    assert base["scenarios"]["evaluated"] == 12 and base["scenarios"]["avoidable"] == 12
    assert base["controllers"]["b"]["collisions"] == 2
    assert base["controllers"]["b"]["ci95"] == pytest.approx(list(wilson(2, 12)))
    worse = summarize(sweep, _rows({k: [k < 10, True] for k in range(12)}))
    assert worse["scenarios"]["unavoidable"] == 10 and worse["scenarios"]["avoidable"] == 2
    assert worse["controllers"]["a"]["avoidable"]["collisions"] == 0
    drift = compare(worse, base)
    assert drift["drift"] == ["a", "b"]  # 10 flips one way each: McNemar p = 2 / 2**10
    assert drift["controllers"]["a"]["p_value"] == pytest.approx(2 / 2**10)
    assert drift["controllers"]["b"]["newly_colliding"] == 10 and drift["controllers"]["b"]["newly_avoiding"] == 0
    assert compare(base, base)["drift"] == []
    few = summarize(sweep, _rows({k: [k < 3, k < 2] for k in range(12)}))
    assert compare(few, base)["drift"] == []  # 3 flips: p = 0.25, listed but no drift
    assert len(compare(few, base)["controllers"]["a"]["flips"]) == 3


def test_a_scenario_starting_too_close_or_with_an_error_is_counted_apart(tiny):
    rows = _rows({0: [True, False], 1: [True, True], 2: [False, False]}, labels=tiny.spec.labels())
    rows[0]["initial_distance"] = 0.01  # scenario 0 starts within 2 cm
    rows[4]["error"], rows[4]["collision"] = "RuntimeError: boom", None  # scenario 2, first controller
    s = summarize(tiny, rows)["scenarios"]
    assert (s["too_close"], s["errors"], s["evaluated"], s["unavoidable"]) == (1, 1, 1, 1)


# ----------------------------------------------------------------------------- the sweep file
@pytest.mark.parametrize("old, new, message", [
    ("axes:\n", "axes:\n  speedz: [0.1, 0.2]\n", "tiny.yaml:19: field 'axes.speedz': unknown axis 'speedz'"),
    ("speed: [1.0, 1.5]", "speed: [1.5, 0.1]", "tiny.yaml:22: field 'axes.approach.speed': empty range: "
                                               "min 1.5 > max 0.1"),
    ("robots: [indy7]", "robots: []", "tiny.yaml:19: field 'axes.robots': empty"),
    ("type: velocity_damper}", "type: velocity_dampr}", "tiny.yaml:17: field 'base.controllers[1].type'"),
    ("robots: [indy7]", "robots: [indy7]\n  controllers: [velocity dampr]",
     "tiny.yaml:20: field 'axes.controllers[0]': unknown controller label 'velocity dampr'"),
    ("robots: [indy7]", "robots: [indy8]", "tiny.yaml:19: field 'axes.robots.indy8'"),
    ("{name: cp5, link: 5}", "{name: cp5, link: 9}", "tiny.yaml:9: field 'base.control_points[1].link'"),
    ("  approach:\n", "  approach:\n    kinds: {singular: 1, sideways: 2}\n",
     "tiny.yaml:21: field 'axes.approach.kinds.sideways': unknown approach kind"),
])
def test_sweep_file_errors_name_the_file_line_and_key(tmp_path, old, new, message):
    assert old in TINY
    with pytest.raises(SweepConfigError) as err:
        load_sweep(_write(tmp_path, TINY.replace(old, new, 1)))
    assert message in str(err.value), str(err.value)


def test_shipped_sweeps_validate_and_approach_has_the_reference_size():
    names = list(list_configs("sweeps", dirs=[shipped_configs()]))
    assert {"smoke", "approach"} <= set(names)
    approach = load_sweep("approach")
    assert approach.spec.scenarios >= 1000
    assert set(approach.spec.axes.robots) >= {"indy7", "modman6", "modman7"}
    assert len(approach.spec.labels()) == 7
    assert "invariance + preparatory (whole body)" in approach.spec.labels()
    smoke = load_sweep("smoke")
    assert 10 <= smoke.spec.scenarios <= 30
    assert smoke.spec.labels() == approach.spec.labels()


def test_misspelled_sweep_name_suggests_the_shipped_one(capsys):
    assert main(["sweep", "smok", "--only", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown sweep 'smok'; did you mean smoke" in err[0]


def test_list_sweeps(capsys):
    assert main(["list", "sweeps"]) == 0
    out = capsys.readouterr().out
    assert "smoke" in out and "approach" in out


# ----------------------------------------------------------------------------- scenarios
def test_scenario_k_is_a_pure_function_of_the_file_and_k(tmp_path, tiny):
    again = load_sweep(_write(tmp_path, TINY, "copy.yaml"))
    for k in range(tiny.spec.scenarios):
        a, b = scenario(tiny, k), scenario(again, k)
        assert a.data == b.data and a.labels == b.labels
    assert scenario(tiny, 0).data["q0"] != scenario(tiny, 1).data["q0"]
    with pytest.raises(ValueError, match="scenarios 0..3"):
        scenario(tiny, 4)


def test_approach_scenarios_start_clear_of_the_arm_and_cover_every_kind():
    from sim.sweep_geometry import distance_to_segments, robot_model, skeleton

    sweep = load_sweep("approach")
    kinds, near = set(), 0
    for k in range(25):
        s = scenario(sweep, k)
        kinds.add(s.labels["approach"])
        near += s.labels["near_singular"]
        robot, model = robot_model(s.data["robot"])
        assert validate_experiment(s.data).robot == s.labels["robot"]  # an ordinary experiment
        assert s.data["duration"] <= sweep.spec.base.duration
        segs = skeleton(model, s.data["q0"], robot.tool_frames)
        for o in s.data["objects"]:
            tr = o["trajectory"]
            start = tr.get("start") or (tr.get("points") or [None])[0]
            if start is not None:
                assert distance_to_segments(start, segs) > o["radius"] + sweep.spec.axes.objects.margin
    assert kinds == {"singular", "point", "link", "crossing", "waypoints"}
    assert 0 < near < 25


def test_near_singular_search_finds_a_singular_configuration():
    import numpy as np

    from invariance.measures.control_points import ControlPoint, ControlPointSet
    from sim.sweep_geometry import near_singular, robot_model, sigma_min

    robot, model = robot_model("indy7")
    cps = ControlPointSet(model, [ControlPoint(link=5, name="cp5")], compiled=False)
    q = np.array([0.3, -1.0, 1.2, 0.4, 0.5, 0.0])
    q_s = near_singular(cps, q, robot.lower_limits, robot.upper_limits, steps=72)
    assert sigma_min(cps, q) > 0.1 and sigma_min(cps, q_s) < 0.05 * sigma_min(cps, q)  # generic, then near-singular
    assert np.all(q_s >= robot.lower_limits) and np.all(q_s <= robot.upper_limits)


# ----------------------------------------------------------------------------- running (in this process)
def test_only_runs_one_scenario_and_rows_have_every_column(tmp_path, tiny):
    rows = run_sweep(tiny, tmp_path / "out", workers=0, only=[2], progress=False)
    assert [r["scenario"] for r in rows] == [2, 2] and [r["controller"] for r in rows] == tiny.spec.labels()
    for r in rows:
        assert r.get("error") is None and isinstance(r["collision"], bool)
        assert r["initial_distance"] > 0.02 and r["wall_time"] > 0
    stored = read_rows(tmp_path / "out" / RESULTS)
    assert _outcome(stored) == _outcome(rows)
    assert (tmp_path / "out" / RESULTS).read_text().splitlines()[0] == ",".join(COLUMNS)


def test_a_raising_controller_or_scenario_is_an_error_row_and_the_sweep_goes_on(tmp_path, tiny, monkeypatch):
    import sim.runner
    import sim.sweep_scenarios

    real_sim, real_scen = sim.runner.simulate, sim.sweep_scenarios.scenario

    def flaky_simulate(spec, *a, **kw):
        if spec.controllers[0]["label"] == "velocity damper":
            raise RuntimeError("boom in the damper")
        return real_sim(spec, *a, **kw)

    def flaky_scenario(sweep, k):
        if k == 1:
            raise ValueError("cannot draw")
        return real_scen(sweep, k)

    monkeypatch.setattr(sim.runner, "simulate", flaky_simulate)
    monkeypatch.setattr(sim.sweep_scenarios, "scenario", flaky_scenario)
    rows = run_sweep(tiny, tmp_path / "out", workers=0, only=[0, 1], progress=False)
    by = {(r["scenario"], r["controller"]): r for r in rows}
    assert by[(0, "repulsive only")]["error"] is None and by[(0, "repulsive only")]["min_distance"] is not None
    assert by[(0, "velocity damper")]["error"] == "RuntimeError: boom in the damper"
    assert by[(0, "velocity damper")]["collision"] is None
    assert by[(1, "repulsive only")]["error"] == by[(1, "velocity damper")]["error"] == "ValueError: cannot draw"
    assert summarize(tiny, rows)["scenarios"]["errors"] == 2


def test_resume_after_a_kill_runs_only_the_missing_scenarios(tmp_path, tiny, monkeypatch):
    out = tmp_path / "out"
    full = run_sweep(tiny, out, workers=0, progress=False)
    assert len(full) == 2 * tiny.spec.scenarios
    table = out / RESULTS
    text = table.read_text()
    cut = text.rfind("\n", 0, len(text) - 1)  # the last row ...
    table.write_text(text[: cut + 1 + 20])  # ... cut mid-line, as a killed write leaves it
    last = full[-1]["scenario"]
    ran = []
    real = sweep_run.scenario_rows
    monkeypatch.setattr(sweep_run, "scenario_rows", lambda js, k, dirs=(): ran.append(k) or real(js, k, dirs))
    with pytest.raises(SweepError, match="already holds a sweep"):
        run_sweep(tiny, out, workers=0, progress=False)
    resumed = run_sweep(tiny, out, workers=0, resume=True, progress=False)
    assert ran == [last]  # the scenario that had lost a row; the others were kept
    assert _outcome(resumed) == _outcome(full)
    assert _outcome(read_rows(table)) != [] and len(read_rows(table)) == len(full)
    changed = load_sweep(_write(tmp_path, TINY.replace("seed: 3", "seed: 4")))
    with pytest.raises(SweepError, match="another sweep file"):
        run_sweep(changed, out, workers=0, resume=True, progress=False)


SENSED_DYNAMIC = ("  approach:\n", "  sensing: {ideal: 0.0, latency: [0.01, 0.02], noise: [0.002, 0.004]}\n"
                                   "  actuation: {kinematic: 0.0, dynamic: 1.0}\n  approach:\n")


@pytest.mark.parametrize("edit", [None, SENSED_DYNAMIC], ids=["ideal-kinematic", "sensed-dynamic"])
def test_exported_scenario_runs_identically_as_an_experiment(tmp_path, edit):
    tiny = load_sweep(_write(tmp_path, TINY.replace(*edit) if edit else TINY))
    rows = run_sweep(tiny, tmp_path / "out", workers=0, only=[3], progress=False)
    path = export_scenario(tiny, 3, tmp_path / "s3.yaml")
    data = yaml.safe_load(path.read_text())
    assert data["name"] == "tiny_3"
    if edit:
        assert data["mode"] == "dynamic" and 0.002 <= data["sensing"]["noise"] <= 0.004
        assert rows[0]["mode"] == "dynamic" and rows[0]["sensing"] == "sensed"
    result = Experiment.load(path).run()
    for r in rows:
        m = result.metrics[r["controller"]]
        assert m["min_distance"] == r["min_distance"] and m["collision"] == r["collision"]
        assert m["first_contact_time"] == r["first_contact_time"]


def test_a_scenario_does_not_depend_on_the_order_of_the_keys_and_export_draws_what_the_run_did(tmp_path):
    """The workers get the sweep as JSON with sorted keys: the draws must not depend on key order
    (once, --export wrote another scenario than the one the sweep ran when the kinds were not
    listed alphabetically)."""
    axes = ("  robots: [indy7]\n  approach:\n",
            "  robots: [modman6, indy7]\n  approach:\n    kinds: {singular: 1, point: 1, crossing: 1}\n")
    listed = load_sweep(_write(tmp_path, TINY.replace(*axes), "a.yaml"))
    flipped = load_sweep(_write(tmp_path, TINY.replace(*axes).replace("[modman6, indy7]", "[indy7, modman6]").replace(
        "{singular: 1, point: 1, crossing: 1}", "{crossing: 1, point: 1, singular: 1}"), "b.yaml"))
    labels = [scenario(listed, k).labels for k in range(4)]
    assert labels == [scenario(flipped, k).labels for k in range(4)]
    assert len({lab["approach"] for lab in labels}) > 1
    row = run_sweep(listed, tmp_path / "out", workers=0, only=[1], progress=False)[0]  # the sweep's own path
    data = yaml.safe_load(export_scenario(listed, 1, tmp_path / "s1.yaml").read_text())
    assert row["approach"] == labels[1]["approach"] and row["robot"] == labels[1]["robot"] == data["robot"]


def test_cli_only_and_export(tmp_path, capsys):
    path = _write(tmp_path, TINY)
    assert main(["sweep", str(path), "--export", "1", str(tmp_path / "one.yaml")]) == 0
    assert (tmp_path / "one.yaml").is_file()
    assert main(["sweep", str(path), "--only", "1", "--quiet", "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "repulsive only" in out and "velocity damper" in out and "1 of 4 scenarios run" in out
    assert main(["sweep", str(path), "--only", "7"]) == 2
    assert "scenarios 0..3" in capsys.readouterr().err


def test_cli_compare_lists_flips_and_exits_1_on_a_significant_change(tmp_path, capsys, monkeypatch):
    import functools

    import sim.sweep_report

    path = _write(tmp_path, TINY)
    out = tmp_path / "out"
    args = ["sweep", str(path), "--workers", "0", "--out", str(out), "--resume", "--quiet", "--no-plots"]
    assert main(args[:6] + ["--quiet", "--no-plots"]) == 0
    assert main(args + ["--compare", str(out)]) == 0  # against itself: no drift
    summary = json.loads((out / "summary.json").read_text())
    flipped = dict(summary, outcomes={k: [1 - v[0], v[1]] for k, v in summary["outcomes"].items()})
    (tmp_path / "base.json").write_text(json.dumps(flipped))
    capsys.readouterr()
    assert main(args + ["--compare", str(tmp_path / "base.json")]) == 0  # 4 flips: p >= 0.125
    printed = capsys.readouterr().out
    assert "ok repulsive only" in printed and printed.count("flipped: scenario") == 4
    # at alpha > 1 every change is significant: the command's exit code and output on drift
    monkeypatch.setattr(sim.sweep_report, "compare", functools.partial(sim.sweep_report.compare, alpha=1.01))
    assert main(args + ["--compare", str(tmp_path / "base.json")]) == 1
    assert "DRIFT repulsive only" in capsys.readouterr().out
    assert "repulsive only" in json.loads((out / "compare.json").read_text())["drift"]


def test_unreachable_scheduler_is_one_line_and_exit_code_2(tmp_path, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free once closed: nothing listens there
    t0 = time.perf_counter()
    rc = main(["sweep", str(_write(tmp_path, TINY)), "--scheduler", f"tcp://127.0.0.1:{port}", "--timeout", "1",
               "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and time.perf_counter() - t0 < 15
    assert err[-1].startswith("invariance sweep: error: cannot reach the Dask scheduler at tcp://127.0.0.1:")


# ----------------------------------------------------------------------------- Dask (local clusters)
@pytest.mark.slow
def test_same_rows_on_one_and_two_workers_and_a_cold_shared_cache(tmp_path, monkeypatch):
    """Two workers build the compiled kernels into one empty cache at the same time (file locks):
    no error rows, the same rows as one worker, a clean cache (every library with its hash).
    Half the scenarios sensed (noise drawn from their seed), half dynamic."""
    mixed = (SENSED_DYNAMIC[0], SENSED_DYNAMIC[1].replace("ideal: 0.0", "ideal: 0.5").replace(
        "kinematic: 0.0, dynamic: 1.0", "kinematic: 1.0, dynamic: 1.0"))
    tiny = load_sweep(_write(tmp_path, TINY.replace(*mixed)))
    assert {scenario(tiny, k).labels["sensing"] for k in range(4)} == {"ideal", "sensed"}
    monkeypatch.setenv("INVARIANCE_CACHE", str(tmp_path / "cache"))
    two = run_sweep(tiny, tmp_path / "two", workers=2, progress=False)
    one = run_sweep(tiny, tmp_path / "one", workers=1, progress=False)
    assert all(r.get("error") is None for r in two)
    assert _outcome(two) == _outcome(one)
    libs = list((tmp_path / "cache").glob("inv_*.so"))
    assert libs and all(p.with_name(p.name + ".sha256").is_file() for p in libs)
    assert not list((tmp_path / "cache").glob("*.tmp"))


@pytest.mark.slow
def test_smoke_sweep_on_a_two_worker_local_cluster(tmp_path, capsys):
    out = tmp_path / "smoke"
    t0 = time.perf_counter()
    assert main(["sweep", "smoke", "--workers", "2", "--out", str(out), "--quiet"]) == 0
    wall = time.perf_counter() - t0
    summary = json.loads((out / "summary.json").read_text())
    smoke = load_sweep("smoke")
    assert summary["scenarios"]["run"] == smoke.spec.scenarios and summary["scenarios"]["errors"] == 0
    assert set(summary["controllers"]) == set(smoke.spec.labels())
    for f in ["results.csv", "summary.md", "min_distance_cdf.png", "heatmap_invariance_preparatory.png"]:
        assert (out / f).is_file()
    assert len(read_rows(out / RESULTS)) == smoke.spec.scenarios * len(smoke.spec.labels())
    print(f"smoke sweep: {wall:.1f} s wall on 2 workers")


def _children(pid: int) -> set[int]:
    """Every descendant of ``pid`` (from /proc)."""
    kids: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        kids.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = set(), [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            found.add(c)
            todo.append(c)
    return found


def _alive(pid: int) -> bool:
    """Running (not gone, not a zombie awaiting its parent)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_ctrl_c_stops_a_sweep_on_a_local_cluster_its_workers_too_and_keeps_the_rows(tmp_path):
    """SIGINT (Ctrl-C) to the command alone: exit code 130 within seconds, the worker processes
    gone, the finished scenarios' rows kept for --resume."""
    import signal
    import subprocess
    import sys

    path = _write(tmp_path, TINY.replace("scenarios: 4", "scenarios: 40").replace("duration: 0.12", "duration: 0.5"))
    out = tmp_path / "out"
    # as from a terminal: SIGINT at its default even if this test runs where it is ignored (a
    # background job of a non-interactive shell, e.g. CI started with `&`), which the child would inherit
    proc = subprocess.Popen([sys.executable, "-m", "sim.cli", "sweep", str(path), "--out", str(out), "--workers", "2"],
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / RESULTS).is_file() and len(read_rows(out / RESULTS)) >= 2:
            break
        time.sleep(0.2)
    assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
    workers = _children(proc.pid)
    assert len(workers) >= 2
    proc.send_signal(signal.SIGINT)
    rc = proc.wait(timeout=30)
    err = proc.stderr.read() if proc.stderr else ""
    assert rc == 130, err
    assert "interrupted: partial output in" in err
    time.sleep(1.0)
    assert not {p for p in workers if _alive(p)}
    kept = read_rows(out / RESULTS)
    assert kept and len(kept) < 80 and len(kept) % 2 == 0  # whole scenarios only


def test_the_acceleration_limit_reaches_every_scenario_and_ramps_velocity_commands(tmp_path):
    """``axes.actuation.acceleration_limit`` goes into every scenario (either mode) and the world ramps
    the velocity damper's commands at it; without it the damper's velocity jumps within one step."""
    text = TINY + "  actuation: {kinematic: 1, dynamic: 1, acceleration_limit: 40.0}\n"
    sweep = load_sweep(_write(tmp_path, text))
    assert all(scenario(sweep, k).data["acceleration_limit"] == 40.0 for k in range(4))
    assert "acceleration_limit" not in scenario(load_sweep(_write(tmp_path, TINY, "free.yaml")), 0).data
    jumps = {}
    for limit in (None, 40.0):
        path = export_scenario(sweep, 1, tmp_path / f"s1_{limit}.yaml")
        data = yaml.safe_load(path.read_text())
        data["mode"] = "kinematic"
        data["controllers"] = [c for c in data["controllers"] if c["label"] == "velocity damper"]
        data.pop("actuation", None)
        if limit is None:
            data.pop("acceleration_limit")
        path.write_text(yaml.safe_dump(data))
        a = Experiment.load(path).run().series["velocity damper"]
        dq = np.stack([a[c] for c in sorted(a) if c.startswith("dq_")], axis=1)
        jumps[limit] = np.abs(np.diff(dq, axis=0)).max() / data["dt"]
    assert jumps[40.0] <= 40.0 * (1 + 1e-9)
    assert jumps[None] > 400.0  # the damper asks for more than the arm can do
