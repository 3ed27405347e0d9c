"""Interactive replay of a run in the browser: one self-contained HTML file (``invariance replay DIR``).

:func:`write_replay` reads a run directory (or a :class:`~sim.recorded_run.RecordedRun`) and writes
``DIR/replay.html``: the arm (the URDF's visuals, in their materials' colours), the objects, the
danger region of each object (translucent orange sphere, as in the video), the control points
(green, red inside a danger region; drawn over the links that hold them) and the closest-distance
line (magenta), for every controller of the run side by side (or overlaid: one button), with a
time slider, play/pause, speed, a legend with each controller's live distance (click a name to hide
its arm) and orbit/zoom with the mouse. Everything is inlined: the file opens without a network
and without a server.

Why meshcat's viewer: ``meshcat`` (pip) ships its three.js viewer as one minified script
(``meshcat/viewer/dist/main.min.js``, 0.85 MB, three.js r132 with orbit controls and a scene tree),
the same file meshcat's own static HTML export inlines. That export goes through meshcat-python's
ZMQ server only to collect the scene commands; here the commands are built directly (three.js
object JSON) and written into the page next to the script, so no server, port or subprocess is
involved. viser was the other candidate: its viewer is a client build of many files served by a
running Python server, not one offline file. The page's own script (``sim/replay_page.html``, about
200 lines) is the player: it moves the scene nodes to the recorded states of each frame.

What is replayed: every k-th recorded row, k = round(1/(fps·dt)) (:func:`~sim.recorded_run.frame_indices`;
30 fps by default: 91 frames of a 3 s run), each written into a headless PyBullet world by
:class:`~sim.recorded_run.Replayer` (the same replay the video renders), which gives the URDF link
frames, the control points, the danger flags and the closest points. Numbers are rounded to 10 µm
and 1e-6 (quaternions) in the page.

The page reads options from its URL fragment: ``replay.html#t=1.5`` (show that time, paused),
``#show=repulsive_psd`` (only these controllers, by folder name, comma-separated),
``#layout=overlay``, ``#ui=0`` (no controls, for screenshots).
"""
from __future__ import annotations

import importlib.resources
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ExperimentError
from .recorded_run import RecordedRun, Replayer

DEFAULT_FPS = 30.0
FILE_NAME = "replay.html"
FILL = 0.7  # of the narrower side of the window the scene fills at first (the video: 0.8)
FLOOR_STEP = 0.1  # m between the floor's grid lines
BACKGROUND = ((0.97, 0.97, 0.98), (0.80, 0.82, 0.85))  # top, bottom of the page's gradient
DANGER_RGBA = (1.0, 0.55, 0.0, 0.25)
LINE_RGB = (220 / 255, 0.0, 220 / 255)
SAFE_RGB = (0.0, 170 / 255, 0.0)
IN_DANGER_RGB = (220 / 255, 0.0, 0.0)
FALLBACK_COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink",
                   "tab:gray", "tab:olive", "tab:cyan"]
_RX90 = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # three.js cylinders run along y


class ReplayError(ExperimentError, ValueError):
    """A replay option is invalid, or the run cannot be replayed."""


def meshcat_viewer_script() -> str:
    """The meshcat viewer's bundled script (three.js and the viewer), from the installed ``meshcat``
    package (found, not imported: its Python side, a ZMQ server, is not used)."""
    import importlib.util

    spec = importlib.util.find_spec("meshcat")
    locations = list(spec.submodule_search_locations or []) if spec is not None else []
    for folder in locations:
        path = Path(folder) / "viewer" / "dist" / "main.min.js"
        if path.is_file():
            return path.read_text(encoding="utf-8")
    raise ReplayError("the meshcat viewer script (meshcat/viewer/dist/main.min.js) is not installed: "
                      "pip install meshcat")


def write_replay(run: RecordedRun | str | Path, out: str | Path | None = None, fps: float = DEFAULT_FPS) -> Path:
    """Write the replay page of a run (a run directory or a :class:`RecordedRun`); default
    ``<run dir>/replay.html``. Returns the path."""
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ReplayError(f"fps={fps!r}: must be a positive number")
    if not isinstance(run, RecordedRun):
        run = RecordedRun.load(run)
    if out is None:
        if run.folder is None:
            raise ReplayError("give out (a file): the run was not read from a directory")
        out = Path(run.folder) / FILE_NAME
    out = Path(out)
    if out.is_dir():
        raise ReplayError(f"{out}: is a directory; give a file name (e.g. {out / FILE_NAME})")
    text = replay_html(run, fps)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, out)
    return out


def replay_html(run: RecordedRun, fps: float = DEFAULT_FPS) -> str:
    """The replay page of a run as text (see the module docstring)."""
    scene = build_scene(run, fps)
    page = importlib.resources.files("sim").joinpath("replay_page.html").read_text(encoding="utf-8")
    head, rest = page.split("/*MESHCAT*/", 1)
    middle, tail = rest.split("/*SCENE*/", 1)
    data = json.dumps(scene, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    title = f"{run.spec.name}: replay"
    head = head.replace("__TITLE__", title.replace("&", "&amp;").replace("<", "&lt;"))
    return head + meshcat_viewer_script() + middle + data + tail


# ---------------------------------------------------------------------------- scene
def build_scene(run: RecordedRun, fps: float = DEFAULT_FPS) -> dict[str, Any]:
    """The page's data: meshcat scene commands, per controller the recorded states of its nodes, cameras."""
    from modules.urdf import urdf_visuals

    from .video import FOV_DEG, frame_camera

    visuals = urdf_visuals(Path(run.urdf).read_text(encoding="utf-8"))
    commands: list[dict] = [
        {"type": "set_property", "path": "/Background", "property": "top_color", "value": list(BACKGROUND[0])},
        {"type": "set_property", "path": "/Background", "property": "bottom_color", "value": list(BACKGROUND[1])},
        {"type": "set_property", "path": "/Axes", "property": "visible", "value": False},
        {"type": "set_property", "path": "/Grid", "property": "visible", "value": False},  # the page draws its own
    ]
    controllers, clouds, times = [], [], None
    base = up = None
    reach = 0.0
    colors = _colors(run.controllers)
    for i, c in enumerate(run.controllers):
        with Replayer(run.spec, run.urdf, run.recorders[c.label], c) as rp:
            rows = rp.frame_rows(fps)
            if len(rows) == 0:
                raise ReplayError(f"controller {c.label!r}: the time series has no rows")
            frames = [rp.frame(k) for k in rows]
            cloud, reach = rp.sweep(rows)
            base, up = rp.base, rp.base[:3, 2]
            entry, cmds = _controller_scene(rp, frames, visuals, reach, colors[c.label])
        t = [round(f.t, 6) for f in frames]
        times = t if times is None or len(t) > len(times) else times
        commands += cmds
        controllers.append(entry)
        clouds.append(cloud)
    assert base is not None and up is not None
    # cameras: the video's fixed oblique view, of all controllers overlaid and of them side by side
    everything = np.vstack(clouds)
    overlay = frame_camera(everything, base[:3, 3], base[:3, :3], reach, 16, 9, FILL)
    right = np.cross(np.subtract(overlay.target, overlay.eye), up)
    right /= np.linalg.norm(right)
    spacing = max(max(float(np.ptp(c @ right)) for c in clouds) * 1.15, 0.3)
    n = len(controllers)
    offsets = [((k - (n - 1) / 2) * spacing * right) for k in range(n)]
    shifted = np.vstack([c + o for c, o in zip(clouds, offsets)])
    side = frame_camera(shifted, base[:3, 3], base[:3, :3], reach, 16, 9, FILL)
    for entry, o, cloud in zip(controllers, offsets, clouds):
        entry["offset"] = _r(o)
        centre = 0.5 * (cloud.min(axis=0) + cloud.max(axis=0)) if len(cloud) else base[:3, 3]
        top = float(np.max(cloud @ up)) if len(cloud) else float(base[:3, 3] @ up) + 1.0
        entry["anchor"] = _r(centre + (top - float(centre @ up) + 0.05 * reach) * up)  # above the middle of its sweep
    commands += _floor(shifted, base, reach)
    return {"version": 1, "experiment": run.spec.name, "times": times, "fps": fps, "fov": FOV_DEG,
            "commands": commands, "controllers": controllers,
            "palette": [list(SAFE_RGB), list(IN_DANGER_RGB)],
            "cameras": {"side": _camera(side), "overlay": _camera(overlay)}}


def _controller_scene(rp: Replayer, frames, visuals, reach: float, color: str) -> tuple[dict, list[dict]]:
    from modules import lie

    from .experiment_files import slug

    s = slug(rp.controller.label)
    root = f"/replay/{s}"
    commands: list[dict] = []
    nodes: list[dict] = []
    scale = max(reach, 0.3)
    index = {name: k for k, name in enumerate(rp.link_names)}
    by_link: dict[str, list] = {}
    for v in visuals:
        by_link.setdefault(v.link, []).append(v)
    for link, vis in by_link.items():
        if link not in index:
            continue
        path = f"{root}/robot/{_name(link)}"
        for j, v in enumerate(vis):
            geom = _geometry(v.shape, v.size)
            if geom is None:
                continue
            matrix = v.origin @ _RX90 if v.shape == "cylinder" else v.origin
            commands.append(_set_object(f"{path}/{j}", geom, _material(v.rgba), matrix))
        k = index[link]
        P = np.array([f.link_positions[k] for f in frames])
        Qs = _continuous([lie.quaternion_from_matrix(f.link_rotations[k]) for f in frames])
        nodes.append({"path": path, "p": _r(P), "q": _r(Qs, 6)})
    for o in rp.objects:
        P = np.array([f.objects[o.name] for f in frames])
        ok = np.all(np.isfinite(P), axis=1)
        P = np.where(ok[:, None], P, 0.0)
        geom = {"type": "SphereGeometry", "radius": o.radius, "widthSegments": 32, "heightSegments": 16} \
            if hasattr(o.shape, "radius") else \
            {"type": "BoxGeometry", **dict(zip(("width", "height", "depth"), (2 * h for h in o.shape.half_extents)))}
        path = f"{root}/objects/{_name(o.name)}"
        quat = np.asarray(o.orientation, float)
        commands.append(_set_object(f"{path}/shape", geom, _material(o.color),
                                    np.block([[_quat_matrix(quat), np.zeros((3, 1))], [np.zeros((1, 3)), 1.0]])))
        nodes.append({"path": path, "p": _r(P), "v": ok.astype(int).tolist()})
        r = rp.danger.get(o.name)
        if r is not None and r > 0:
            dpath = f"{root}/danger/{_name(o.name)}"
            commands.append(_set_object(f"{dpath}/sphere", {"type": "SphereGeometry", "radius": r, "widthSegments": 32,
                                                            "heightSegments": 16},
                                        _material(DANGER_RGBA, depth_write=False), np.eye(4)))
            nodes.append({"path": dpath, "p": _r(P), "v": ok.astype(int).tolist()})
        lpath = f"{root}/line/{_name(o.name)}"
        commands.append(_set_object(f"{lpath}/segment", {"type": "CylinderGeometry", "radiusTop": 0.004 * scale,
                                                         "radiusBottom": 0.004 * scale, "height": 1.0,
                                                         "radialSegments": 12}, _material((*LINE_RGB, 1.0)), np.eye(4)))
        mids, quats, scales, shown = [], [], [], []
        for f in frames:
            d = f.distances.get(o.name)
            a, b = (d.on_robot, d.on_object) if d is not None else (np.full(3, np.nan), np.full(3, np.nan))
            seg = b - a
            length = float(np.linalg.norm(seg)) if np.all(np.isfinite(seg)) else 0.0
            shown.append(int(length > 1e-6))
            mids.append(0.5 * (a + b) if length > 1e-6 else np.zeros(3))
            quats.append(lie.quaternion_from_matrix(_y_to(seg / length)) if length > 1e-6 else np.array([0, 0, 0, 1.0]))
            scales.append([1.0, max(length, 1e-6), 1.0])
        nodes.append({"path": lpath, "p": _r(np.array(mids)), "q": _r(_continuous(quats), 6),
                      "s": _r(np.array(scales)), "v": shown})
    for j, name in enumerate(rp.point_names):
        path = f"{root}/points/{_name(name)}"
        commands.append(_set_object(f"{path}/dot", {"type": "SphereGeometry", "radius": 0.012 * scale,
                                                    "widthSegments": 16, "heightSegments": 12},
                                    _material((*SAFE_RGB, 1.0), on_top=True), np.eye(4)))
        nodes.append({"path": path, "p": _r(np.array([f.points[j] for f in frames])),
                      "c": [int(f.in_danger[j]) for f in frames]})
    dmin = [None if not math.isfinite(f.min_distance) else round(f.min_distance, 5) for f in frames]
    recorded = rp.recorder.arrays()
    dcols = [np.asarray(recorded[k], float) for k in recorded if k.startswith("d_") and k[2:] in rp.danger]
    overall = float(np.nanmin(np.vstack(dcols))) if dcols and np.any(np.isfinite(np.vstack(dcols))) else None
    entry = {"label": rp.controller.label, "slug": s, "path": root, "color": color, "nodes": nodes,
             "dmin": dmin, "min_distance": None if overall is None or not math.isfinite(overall) else round(overall, 5),
             "frames": len(frames)}
    return entry, commands


# ---------------------------------------------------------------------------- three.js object JSON
def _geometry(shape: str, size: tuple[float, ...]) -> dict | None:
    if shape == "cylinder":
        return {"type": "CylinderGeometry", "radiusTop": size[0], "radiusBottom": size[0], "height": size[1],
                "radialSegments": 32}
    if shape == "sphere":
        return {"type": "SphereGeometry", "radius": size[0], "widthSegments": 32, "heightSegments": 16}
    if shape == "box":
        return {"type": "BoxGeometry", "width": size[0], "height": size[1], "depth": size[2]}
    return None  # meshes: the exporter writes none


def _material(rgba, depth_write: bool = True, on_top: bool = False) -> dict:
    r, g, b = (min(255, max(0, int(round(255 * x)))) for x in rgba[:3])
    alpha = float(rgba[3]) if len(rgba) > 3 else 1.0
    m = {"type": "MeshPhongMaterial", "color": (r << 16) | (g << 8) | b, "shininess": 40, "opacity": alpha,
         "transparent": alpha < 1.0, "depthWrite": depth_write}
    if on_top:
        m["depthTest"] = False
    return m


def _set_object(path: str, geometry: dict, material: dict, matrix: np.ndarray) -> dict:
    gid, mid, oid = f"{path}#geometry", f"{path}#material", f"{path}#object"
    obj: dict[str, Any] = {"uuid": oid, "type": "Mesh", "geometry": gid, "material": mid,
                           "matrix": [round(float(x), 9) for x in np.asarray(matrix, float).T.reshape(-1)]}
    if material.get("depthTest") is False:
        obj["renderOrder"] = 10
    return {"type": "set_object", "path": path,
            "object": {"metadata": {"version": 4.5, "type": "Object"}, "geometries": [{"uuid": gid, **geometry}],
                       "materials": [{"uuid": mid, **material}], "object": obj}}


def _floor(cloud: np.ndarray, base: np.ndarray, reach: float) -> list[dict]:
    """A square grid in the base's xy plane under what the run sweeps (lines every FLOOR_STEP)."""
    R, p = base[:3, :3], base[:3, 3]
    local = (np.asarray(cloud, float) - p) @ R if len(cloud) else np.zeros((1, 3))
    lo = np.floor((np.minimum(local.min(axis=0), -0.5 * reach) - 0.2) / FLOOR_STEP) * FLOOR_STEP
    hi = np.ceil((np.maximum(local.max(axis=0), 0.5 * reach) + 0.2) / FLOOR_STEP) * FLOOR_STEP
    xs = np.arange(lo[0], hi[0] + 1e-9, FLOOR_STEP)
    ys = np.arange(lo[1], hi[1] + 1e-9, FLOOR_STEP)
    seg = [[x, lo[1], 0.0, x, hi[1], 0.0] for x in xs] + [[lo[0], y, 0.0, hi[0], y, 0.0] for y in ys]
    pts = np.asarray(seg, float).reshape(-1, 3) @ R.T + p
    gid, mid = "floor#geometry", "floor#material"
    geometry = {"uuid": gid, "type": "BufferGeometry",
                "data": {"attributes": {"position": {"itemSize": 3, "type": "Float32Array", "array": _r(pts, 4),
                                                     "normalized": False}}}}
    material = {"uuid": mid, "type": "LineBasicMaterial", "color": 0x9a9ca0, "transparent": True, "opacity": 0.8}
    obj = {"uuid": "floor#object", "type": "LineSegments", "geometry": gid, "material": mid,
           "matrix": np.eye(4).reshape(-1).tolist()}
    return [{"type": "set_object", "path": "/replay_floor",
             "object": {"metadata": {"version": 4.5, "type": "Object"}, "geometries": [geometry],
                        "materials": [material], "object": obj}}]


def _camera(cam) -> dict:
    return {"eye": _r(np.asarray(cam.eye)), "target": _r(np.asarray(cam.target)), "up": _r(np.asarray(cam.up))}


# ---------------------------------------------------------------------------- helpers
def _r(a, digits: int = 5):
    return np.round(np.asarray(a, float), digits).reshape(-1).tolist()


def _name(name: str) -> str:
    return name.replace("/", "_") or "_"


def _continuous(quats) -> np.ndarray:
    """Quaternions (x, y, z, w) with the sign of each chosen closest to the previous one."""
    Q = np.array(quats, float).reshape(-1, 4)
    for k in range(1, len(Q)):
        if Q[k] @ Q[k - 1] < 0:
            Q[k] = -Q[k]
    return Q


def _y_to(d: np.ndarray) -> np.ndarray:
    """A rotation whose y axis is the unit vector d."""
    x = np.cross(d, [0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.cross(d, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, d, np.cross(x, d)])


def _quat_matrix(q) -> np.ndarray:
    from .world import quat_to_matrix

    return quat_to_matrix([float(x) for x in q])


def _colors(controllers) -> dict[str, str]:
    """label -> hex colour: the same colour as in the run's plots (:func:`sim.plots.controller_colors`)."""
    from matplotlib.colors import to_hex

    from .plots import controller_colors

    return {label: to_hex(c) for label, c in controller_colors(controllers).items()}
