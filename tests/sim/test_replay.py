"""The replay page (sim.replay, `invariance replay`, `invariance run --replay`): one offline file,
the scene it holds, and what headless Chromium draws from it.

The Chromium tests skip when no chromium binary is on PATH, unless INVARIANCE_REQUIRE_CHROMIUM=1
(CI sets it), then they fail. WebGL without a GPU: SwiftShader through ANGLE (CHROMIUM_FLAGS).
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest
import yaml
from PIL import Image

from modules import assemble
from modules.appearance import PALETTE
from modules.urdf import urdf_visuals
from sim import Experiment
from sim.cli import main
from sim.recorded_run import RecordedRun, RunDirError, frame_indices
from sim.recorder import Recorder
from sim.replay import BACKGROUND, FILE_NAME, ReplayError, write_replay

SHORT = ["--set", "duration=0.2", "--no-plots", "--quiet"]
ROWS = 200  # 0.2 s at dt = 1 ms
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
                  "--enable-unsafe-swiftshader", "--hide-scrollbars", "--mute-audio", "--no-first-run",
                  "--disable-extensions", "--virtual-time-budget=2000"]


def scene_of(path) -> dict:
    text = path.read_text(encoding="utf-8")
    m = re.search(r"const SCENE = (\{.*?\});\n", text, re.S)
    assert m, "no scene data in the page"
    return json.loads(m.group(1).replace("<\\/", "</"))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "run"
    assert main(["run", *SHORT, "--replay", "--out", str(out)]) == 0
    return out


def test_run_replay_writes_one_page_with_every_controller(run_dir):
    page = run_dir / FILE_NAME
    scene = scene_of(page)
    assert [c["label"] for c in scene["controllers"]] == ["repulsive only", "repulsive + PSD"]
    n = len(frame_indices(ROWS, 1e-3, 30))
    assert n == 7 and len(scene["times"]) == n
    assert scene["times"] == pytest.approx([k * 1e-3 for k in frame_indices(ROWS, 1e-3, 30)])
    for c in scene["controllers"]:
        assert c["frames"] == n and len(c["dmin"]) == n
        for node in c["nodes"]:
            assert len(node["p"]) == 3 * n
    assert 0.8e6 < page.stat().st_size < 1.2e6  # the viewer script (0.85 MB) and the scene


def test_page_is_self_contained(run_dir):
    text = (run_dir / FILE_NAME).read_text(encoding="utf-8")
    assert "MeshCat.Viewer" in text
    assert not re.search(r"<script[^>]*\bsrc\s*=", text, re.I)
    markup = re.sub(r"<script>.*?</script>", "", text, flags=re.S)  # the page outside its two scripts
    assert markup.count("<script") == 0 and len(markup) < 10_000
    assert not re.search(r"<(link|img|iframe|object|embed)\b", markup, re.I)
    assert "@import" not in markup and "url(" not in markup
    # the only addresses in the file are in the viewer script: the XHTML namespace (a name, not fetched)
    # and the live server's websocket, which only Viewer.connect() opens: the page never calls it
    assert set(re.findall(r"(?:https?|wss?)://[^\s\"'<>)`]+", text)) <= {"http://www.w3.org/1999/xhtml",
                                                                       "ws://${location.host}"}
    player = text.rsplit("<script>", 1)[1]
    assert "connect(" not in player and "fetch(" not in player and "XMLHttpRequest" not in player


def test_scene_draws_every_urdf_visual_in_its_material(run_dir):
    scene = scene_of(run_dir / FILE_NAME)
    visuals = urdf_visuals((run_dir / "indy7.urdf").read_text())
    colors = {(round(255 * v.rgba[0]) << 16) | (round(255 * v.rgba[1]) << 8) | round(255 * v.rgba[2])
              for v in visuals}
    assert colors == {(round(255 * c[0]) << 16) | (round(255 * c[1]) << 8) | round(255 * c[2])
                      for name, c in PALETTE.items() if name in {v.material for v in visuals}}
    for c in scene["controllers"]:
        robot = [cmd for cmd in scene["commands"]
                 if cmd["type"] == "set_object" and cmd["path"].startswith(c["path"] + "/robot/")]
        assert len(robot) == len(visuals)
        assert {cmd["object"]["materials"][0]["color"] for cmd in robot} == colors
        paths = {n["path"].rsplit("/", 2)[-2] for n in c["nodes"]}
        assert paths >= {"robot", "objects", "danger", "line", "points"}


def test_link_frames_are_the_recorded_configurations(run_dir):
    """The page's link frames at each frame are the robot's forward kinematics at the recorded q."""
    scene = scene_of(run_dir / FILE_NAME)
    robot = assemble("indy7")
    for c in scene["controllers"]:
        rec = Recorder.from_csv(run_dir / c["slug"] / "timeseries.csv")
        Q = rec.matrix("q")
        link3 = next(n for n in c["nodes"] if n["path"].endswith("/robot/link3"))
        for i, row in enumerate(frame_indices(ROWS, 1e-3, 30)):
            assert link3["p"][3 * i: 3 * i + 3] == pytest.approx(robot.frame_pose(Q[row], "link3")[:3, 3], abs=2e-5)


def test_replay_command_rewrites_the_page(run_dir, tmp_path, capsys):
    out = tmp_path / "page.html"
    assert main(["replay", str(run_dir), "--out", str(out), "--fps", "10"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert len(scene_of(out)["times"]) == len(frame_indices(ROWS, 1e-3, 10)) == 2


def test_run_dir_and_result_give_the_same_scene(tmp_path):
    exp = Experiment.load("indy7_singular_approach", ["duration=0.05"])
    result = exp.run(tmp_path / "r", replay=True, fps=60)
    assert tmp_path / "r" / FILE_NAME in result.files
    again = write_replay(RecordedRun.load(tmp_path / "r"), tmp_path / "again.html", fps=60)
    a, b = scene_of(tmp_path / "r" / FILE_NAME), scene_of(again)
    assert a["times"] == b["times"]
    for ca, cb in zip(a["controllers"], b["controllers"]):
        for na, nb in zip(ca["nodes"], cb["nodes"]):
            assert na["path"] == nb["path"]
            assert np.allclose(na["p"], nb["p"], atol=2e-5)


@pytest.mark.parametrize("make, message", [
    (lambda d: d / "missing", "no such run directory"),
    (lambda d: d, "not the output of `invariance run`"),
])
def test_bad_run_dir_is_one_line_rc2(make, message, tmp_path, capsys):
    rc = main(["replay", str(make(tmp_path))])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and message in err[0]


def test_task_run_and_missing_series_are_refused(run_dir, tmp_path):
    task = tmp_path / "task"
    task.mkdir()
    (task / "config.resolved.yaml").write_text(yaml.safe_dump({"name": "x", "kind": "ik", "params": {}}))
    with pytest.raises(RunDirError, match="only safety experiments"):
        RecordedRun.load(task)
    broken = tmp_path / "broken"
    shutil.copytree(run_dir, broken)
    (broken / "repulsive_psd" / "timeseries.csv").unlink()
    with pytest.raises(RunDirError, match=r"'repulsive \+ PSD' has no time series"):
        RecordedRun.load(broken)
    with pytest.raises(ReplayError, match="fps"):
        write_replay(run_dir, tmp_path / "x.html", fps=0)
    with pytest.raises(ReplayError, match="give out"):
        Experiment.load("indy7_singular_approach", ["duration=0.01"]).run(replay=True)


# ---------------------------------------------------------------------------- headless Chromium
def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    if os.environ.get("INVARIANCE_REQUIRE_CHROMIUM", "") == "1":
        pytest.fail("INVARIANCE_REQUIRE_CHROMIUM=1 but no chromium on PATH (Debian: apt-get install chromium)")
    pytest.skip("no chromium on PATH (Debian: apt-get install chromium); INVARIANCE_REQUIRE_CHROMIUM=1 fails instead")


TILE = (480, 300)  # each view of the screenshot


@pytest.fixture(scope="module")
def turning(tmp_path_factory):
    """A recording in which joint 1 turns by 90° in 1 s (one controller; the ball static beside the arm)."""
    out = tmp_path_factory.mktemp("replay") / "turning"
    one = "controllers=[{label: psd, potential: psd_distance, v_danger: 100, v_emergency: 200}]"
    Experiment.load("indy7_singular_approach", ["duration=0.01", one]).run(out)
    run = RecordedRun.load(out)
    t = np.arange(1001) * 1e-3
    Q = np.tile(np.radians([0, -45, 0, 0, 0, 0]), (len(t), 1))
    Q[:, 0] = np.radians(90) * t
    ball = {f"o_ball_{x}": np.full(len(t), v) for x, v in zip("xyz", (-0.4, -0.5, 0.3))}
    run.recorders["psd"] = Recorder.from_series({"t": t, "q": Q, **ball}, dt=1e-3)
    return run, write_replay(run, out / "turning.html", fps=10)


@pytest.fixture(scope="module")
def screenshot(turning, run_dir, tmp_path_factory):
    """One Chromium screenshot of four views: the turning arm at t = 0 and t = 1, at t = 0 with its
    controller hidden (#show=), and the real run's page (two controllers side by side)."""
    binary = chromium()
    folder = tmp_path_factory.mktemp("chromium")
    page = turning[1]
    views = [f"{page.as_uri()}#t=0&ui=0", f"{page.as_uri()}#t=1&ui=0", f"{page.as_uri()}#t=0&ui=0&show=none",
             f"{(run_dir / FILE_NAME).as_uri()}#t=0.1&ui=0"]
    w, h = TILE
    frames = "".join(f'<iframe src="{src}" style="position:absolute;left:{w * (k % 2)}px;top:{h * (k // 2)}px;'
                     f'width:{w}px;height:{h}px;border:0"></iframe>' for k, src in enumerate(views))
    wrapper = folder / "views.html"
    wrapper.write_text(f"<!DOCTYPE html><html><body style='margin:0'>{frames}</body></html>")
    png = folder / "views.png"
    cmd = [binary, *CHROMIUM_FLAGS, f"--user-data-dir={folder / 'profile'}", f"--window-size={2 * w},{2 * h}",
           f"--screenshot={png}", wrapper.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0 and png.is_file(), f"chromium failed ({proc.returncode}): {proc.stderr[-2000:]}"
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    assert img.shape[:2] == (2 * h, 2 * w)
    return {name: img[h * (k // 2): h * (k // 2 + 1), w * (k % 2): w * (k % 2 + 1)]
            for k, name in enumerate(("t0", "t1", "hidden", "run"))}


def accent(img) -> np.ndarray:
    """Pixels of the joints' blue accent (modules.appearance): clearly bluer than red and green."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (b > r + 50) & (b > g + 15) & (b > 80)


def project(scene, points) -> np.ndarray:
    """Pixel coordinates in a view of TILE of world points, with the page's camera (three.js: vertical fov)."""
    cam = scene["cameras"]["side"]
    eye, target = np.array(cam["eye"]), np.array(cam["target"])
    f = target - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.asarray(points, float) - eye
    w, h = TILE
    tan = np.tan(np.radians(scene["fov"]) / 2)
    x, y = (d @ r) / (d @ f) / (tan * w / h), (d @ u) / (d @ f) / tan
    return np.c_[(x + 1) / 2 * w, (1 - y) / 2 * h]


def link_pixels(scene, frame: int) -> np.ndarray:
    c = scene["controllers"][0]
    pts = [n["p"][3 * frame: 3 * frame + 3] for n in c["nodes"] if "/robot/" in n["path"]]
    return project(scene, np.array(pts) + np.array(c["offset"]))


@pytest.mark.slow
def test_chromium_draws_the_arm_where_it_is(screenshot, turning):
    scene = scene_of(turning[1])
    img = screenshot["t0"]
    mask = accent(img)
    assert mask.sum() > 0.003 * mask.size, "no joint-coloured pixels: the arm is not drawn"
    px = link_pixels(scene, 0)
    margin = 60
    ys, xs = np.nonzero(mask)
    inside = (xs > px[:, 0].min() - margin) & (xs < px[:, 0].max() + margin) & \
             (ys > px[:, 1].min() - margin) & (ys < px[:, 1].max() + margin)
    assert inside.mean() > 0.95, "the arm is drawn away from where its links are"
    top = np.array(BACKGROUND[0]) * 255
    for corner in (img[2, 2], img[2, -3]):  # the page's background
        assert np.abs(corner - top).max() < 12


@pytest.mark.slow
def test_chromium_shows_the_time_asked_for(screenshot, turning):
    scene = scene_of(turning[1])
    a, b = accent(screenshot["t0"]), accent(screenshot["t1"])
    assert b.sum() > 0.003 * b.size
    moved = np.mean(np.argwhere(b), axis=0)[::-1] - np.mean(np.argwhere(a), axis=0)[::-1]  # (x, y) px
    expected = link_pixels(scene, len(scene["times"]) - 1).mean(axis=0) - link_pixels(scene, 0).mean(axis=0)
    assert np.linalg.norm(moved) > 30 and np.linalg.norm(expected) > 30
    cos = moved @ expected / np.linalg.norm(moved) / np.linalg.norm(expected)
    assert cos > 0.8, f"the arm moved by {moved} px, its links by {expected} px"
    assert (a != b).mean() > 0.01


@pytest.mark.slow
def test_chromium_hides_a_deselected_controller_and_shows_both_of_a_run(screenshot):
    assert accent(screenshot["hidden"]).sum() == 0  # #show= names no controller: no arm
    run = accent(screenshot["run"])
    w = run.shape[1]
    assert run[:, : w // 2].sum() > 100 and run[:, w // 2:].sum() > 100  # two arms, side by side
