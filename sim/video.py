"""Videos of a safety experiment's runs: the recorded time series replayed and rendered headlessly.

``invariance run ... --video`` (MP4) or ``--gif`` writes ``DIR/<controller slug>/run.mp4|gif`` per
controller (:meth:`sim.experiment.Experiment.run` with ``video="mp4"|"gif"``). The video is made
*after* the run from what was recorded, so the controller's timing is unaffected: a fresh
:class:`~sim.world.World` (PyBullet ``DIRECT``, no display) loads the same URDF and objects
(:class:`sim.recorded_run.Replayer`, which the browser replay ``sim.replay`` shares), and
for every k-th row of the time series (k = round(1 / (fps·dt)), at least 1; rows 0, k, 2k, ...)
the recorded joint state ``q_i`` and object positions ``o_<object>_x|y|z`` are written into it
and one image is rendered with ``getCameraImage(..., renderer=ER_TINY_RENDERER)``. The file plays
at ``fps`` frames per second (real time when 1/(fps·dt) is an integer).

What a frame shows
    - the arm (its URDF visuals, coloured by module type: :mod:`modules.appearance`) and the
      objects (their colour, as in the run);
    - the danger region: a translucent orange sphere around each object's centre, of the centre
      distance within which a control point counts as in danger for that controller (the
      condition is symmetric, so the sphere around the object is the union of the per-point
      spheres' tests, and there is one per object instead of one per point): hierarchical
      (``V_r = 1/‖x_c - x_o‖``) 1/v_danger; velocity damper r_o + d_i; distance CBF r_o + d_safe;
      none for the other types. The sphere is blended over the scene (alpha 0.3) from a second
      render without it (TinyRenderer draws every shape opaque);
    - the control points (from the robot model at the recorded q): dots drawn over the image,
      green outside the danger region, red inside (they lie inside the links, so they are drawn
      on top);
    - the closest-distance line from the robot's geometry to each object within the measured
      range (PyBullet's closest points, :meth:`sim.measurements.Measurer.distance`, re-measured
      on the replayed state), in magenta, and a caption: controller, t, min distance.

Camera
    A fixed oblique view (azimuth 45° from the base's x axis towards y, 25° elevation above the
    base's xy plane, field of view 45°) of what the run sweeps: the base, the arm's link frames at
    20 rows over the run and the object path (± the object radius). It looks at the centre of
    their box from the distance that fits their bounding sphere (at least half the robot's reach,
    the sum of the distances between consecutive link frames at q0), then is moved twice so that
    their image is centred and fills 80 % of the narrower side (the links have a thickness).
    Nothing is tuned per experiment.

Encoding: imageio (MP4: libx264 yuv420p through the ffmpeg binary that ``imageio-ffmpeg`` ships;
width and height must be even; GIF: Pillow, looping).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from .bullet import pb
from .errors import ExperimentError
from .recorded_run import RecordedRun, Replayer, RunDirError, danger_distance, frame_indices, frame_step

__all__ = ["danger_distance", "frame_indices", "frame_step", "render_frames", "render_videos", "write_video"]

if TYPE_CHECKING:
    from .experiment_config import ControllerSpec, ExperimentSpec
    from .experiment_result import ExperimentResult
    from .recorder import Recorder

FORMATS = ("mp4", "gif")
DEFAULT_FPS = 30.0
DEFAULT_RESOLUTION = (640, 480)
MAX_SIDE = 4096
FOV_DEG = 45.0
FILL = 0.8
AZIMUTH_DEG = 45.0
ELEVATION_DEG = 25.0
BACKGROUND = (1.0, 1.0, 1.0)  # TinyRenderer's clear colour is white
DANGER_RGBA = (1.0, 0.55, 0.0)
DANGER_ALPHA = 0.3
LINE_RGB = (220, 0, 220)
SAFE_RGB = (0, 170, 0)
IN_DANGER_RGB = (220, 0, 0)
_FAR = (0.0, 0.0, 1e4)  # where a hidden body goes


class VideoError(ExperimentError, ValueError):
    """A video option is invalid (format, fps, resolution) or the experiment has no video."""


def parse_resolution(text: str | Sequence[int]) -> tuple[int, int]:
    """``"640x480"`` (or a pair) -> (width, height); both positive and at most 4096."""
    if isinstance(text, str):
        m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
        if not m:
            raise VideoError(f"resolution {text!r}: expected WIDTHxHEIGHT, e.g. 640x480")
        w, h = int(m.group(1)), int(m.group(2))
    else:
        try:
            w, h = (int(x) for x in text)
        except (TypeError, ValueError):
            raise VideoError(f"resolution {text!r}: expected (width, height)") from None
    if not (0 < w <= MAX_SIDE and 0 < h <= MAX_SIDE):
        raise VideoError(f"resolution {w}x{h}: width and height must be in 1..{MAX_SIDE}")
    return w, h


def check_options(fmt: str, fps: float, resolution: str | Sequence[int]) -> tuple[int, int]:
    """Validate a video request before a run; returns the (width, height)."""
    if fmt not in FORMATS:
        raise VideoError(f"video format {fmt!r}: expected one of {FORMATS}")
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise VideoError(f"fps={fps!r}: must be a positive number")
    w, h = parse_resolution(resolution)
    if fmt == "mp4" and (w % 2 or h % 2):
        raise VideoError(f"resolution {w}x{h}: MP4 (yuv420p) needs an even width and height")
    return w, h


# ---------------------------------------------------------------------------- camera
@dataclass(frozen=True)
class Camera:
    """A pinhole camera: PyBullet view and projection matrices (column-major, as PyBullet gives them)."""

    width: int
    height: int
    view: tuple
    projection: tuple
    eye: tuple = (0.0, 0.0, 0.0)  # world position of the camera
    target: tuple = (0.0, 0.0, 0.0)  # the point it looks at
    up: tuple = (0.0, 0.0, 1.0)

    def project(self, points: np.ndarray) -> np.ndarray:
        """World points (N, 3) -> pixel coordinates (N, 2) (x right, y down); NaN behind the camera."""
        p = np.atleast_2d(np.asarray(points, float))
        V = np.asarray(self.view).reshape(4, 4).T
        P = np.asarray(self.projection).reshape(4, 4).T
        h = (P @ V @ np.c_[p, np.ones(len(p))].T).T
        with np.errstate(divide="ignore", invalid="ignore"):
            ndc = h[:, :3] / h[:, 3:4]
        px = np.c_[(ndc[:, 0] + 1) * 0.5 * self.width, (1 - ndc[:, 1]) * 0.5 * self.height]
        px[h[:, 3] <= 0] = np.nan
        return px


def frame_camera(points: np.ndarray, base: np.ndarray, base_rotation: np.ndarray, reach: float,
                 width: int, height: int, fill: float = FILL) -> Camera:
    """The fixed oblique camera of the module docstring, framing ``points`` (N, 3) and the base so
    that their image fills ``fill`` of the narrower side."""
    pts = np.vstack([np.asarray(points, float).reshape(-1, 3), np.asarray(base, float)[None]])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    target = 0.5 * (lo + hi)
    radius = max(float(np.max(np.linalg.norm(pts - target, axis=1))), 0.5 * reach, 0.05)
    R = np.asarray(base_rotation, float)
    up = R[:, 2]
    az, el = np.radians(AZIMUTH_DEG), np.radians(ELEVATION_DEG)
    direction = np.cos(el) * (np.cos(az) * R[:, 0] + np.sin(az) * R[:, 1]) + np.sin(el) * up
    fov = np.radians(FOV_DEG)
    half = min(fov / 2, math.atan(math.tan(fov / 2) * width / height))  # the narrower half-angle
    dist = 1.05 * radius / math.sin(half)
    cam = _look(target, direction, up, dist, radius, width, height)
    for _ in range(2):  # centre the points' image and let it fill `fill` of the narrower side
        px = cam.project(pts)
        if not np.all(np.isfinite(px)):
            break
        ndc = np.c_[px[:, 0] / width * 2 - 1, 1 - px[:, 1] / height * 2]
        mid = 0.5 * (ndc.min(axis=0) + ndc.max(axis=0))
        span = float(np.max(0.5 * (ndc.max(axis=0) - ndc.min(axis=0))))
        right = np.cross(-direction, up)
        right /= np.linalg.norm(right)
        cam_up = np.cross(right, -direction)
        t = dist * math.tan(fov / 2)
        target = target + mid[0] * t * width / height * right + mid[1] * t * cam_up
        dist = max(dist * span / fill, 1.05 * radius)
        cam = _look(target, direction, up, dist, radius, width, height)
    return cam


def _look(target, direction, up, dist, radius, width, height) -> Camera:
    eye = target + dist * direction
    view = pb.computeViewMatrix(eye.tolist(), target.tolist(), up.tolist())
    proj = pb.computeProjectionMatrixFOV(FOV_DEG, width / height, max(0.01, dist - 3 * radius), dist + 3 * radius)
    return Camera(width, height, tuple(view), tuple(proj), tuple(eye.tolist()), tuple(np.asarray(target).tolist()),
                  tuple(np.asarray(up).tolist()))


# ---------------------------------------------------------------------------- rendering
def _render(world_client: int, cam: Camera) -> np.ndarray:
    _, _, rgba, _, _ = pb.getCameraImage(cam.width, cam.height, viewMatrix=cam.view, projectionMatrix=cam.projection,
                                         renderer=pb.ER_TINY_RENDERER, shadow=0,
                                         flags=pb.ER_NO_SEGMENTATION_MASK, physicsClientId=world_client)
    return np.asarray(rgba, np.uint8).reshape(cam.height, cam.width, 4)[:, :, :3]


def _draw_overlay(img: np.ndarray, cam: Camera, points: np.ndarray, in_danger: np.ndarray,
                  lines: list[tuple[np.ndarray, np.ndarray]], caption: str) -> np.ndarray:
    from PIL import Image, ImageDraw, ImageFont

    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im)
    s = max(1.0, cam.height / 360)
    for a, b in lines:
        (ax, ay), (bx, by) = cam.project(np.vstack([a, b]))
        if np.all(np.isfinite([ax, ay, bx, by])):
            draw.line([(ax, ay), (bx, by)], fill=LINE_RGB, width=max(2, int(round(2 * s))))
            for x, y in ((ax, ay), (bx, by)):
                r = 2.5 * s
                draw.ellipse([x - r, y - r, x + r, y + r], fill=LINE_RGB)
    for (x, y), bad in zip(cam.project(points) if len(points) else [], in_danger):
        if np.isfinite(x) and np.isfinite(y):
            r = 4 * s
            draw.ellipse([x - r, y - r, x + r, y + r], fill=IN_DANGER_RGB if bad else SAFE_RGB, outline=(0, 0, 0))
    try:
        font = ImageFont.load_default(size=max(10, int(round(13 * s))))
    except TypeError:  # Pillow < 10.1: the fixed bitmap font
        font = ImageFont.load_default()
    draw.text((6, 4), caption, fill=(0, 0, 0), font=font)
    return np.asarray(im)


def render_frames(spec: "ExperimentSpec", urdf: str | Path, recorder: "Recorder", controller: "ControllerSpec",
                  fps: float = DEFAULT_FPS, resolution: Sequence[int] = DEFAULT_RESOLUTION,
                  rows: Sequence[int] | None = None):
    """Yield the frames (H, W, 3) uint8 of one recorded run (every k-th row, or ``rows``)."""
    width, height = parse_resolution(resolution)
    with Replayer(spec, urdf, recorder, controller) as rp:
        c = rp.world.client
        idx = rp.frame_rows(fps) if rows is None else np.asarray(rows, int)
        dangers = []
        for o in rp.objects:
            r = rp.danger[o.name]
            if r is not None and r > 0:
                vis = pb.createVisualShape(pb.GEOM_SPHERE, radius=r, rgbaColor=[*DANGER_RGBA, 1.0], physicsClientId=c)
                dangers.append((o.name, pb.createMultiBody(baseMass=0.0, baseVisualShapeIndex=vis,
                                                           basePosition=list(_FAR), physicsClientId=c)))
        # the camera: fixed for the run, framing the links over the run and the object path
        cloud, reach = rp.sweep(idx)
        cam = frame_camera(cloud, rp.base[:3, 3], rp.base[:3, :3], reach, width, height)
        for k in idx:
            f = rp.frame(k)
            for _, body in dangers:
                pb.resetBasePositionAndOrientation(body, list(_FAR), [0, 0, 0, 1], physicsClientId=c)
            img = _render(c, cam)
            if dangers:
                for name, body in dangers:
                    pb.resetBasePositionAndOrientation(body, f.objects[name].tolist(), [0, 0, 0, 1], physicsClientId=c)
                shown = _render(c, cam)
                img = np.round((1 - DANGER_ALPHA) * img + DANGER_ALPHA * shown).astype(np.uint8)
            lines = [(d.on_robot, d.on_object) for d in f.distances.values() if np.isfinite(d.distance)]
            dmin = f.min_distance
            dtext = f"{dmin:.3f} m" if np.isfinite(dmin) else "-"
            yield _draw_overlay(img, cam, f.points, f.in_danger, lines,
                                f"{controller.label}   t = {f.t:5.2f} s   d = {dtext}")


def write_video(frames, path: str | Path, fmt: str, fps: float) -> Path:
    """Encode frames (an iterable of (H, W, 3) uint8) as MP4 or GIF."""
    import imageio.v2 as imageio

    path = Path(path)
    if fmt == "mp4":
        with imageio.get_writer(path, format="FFMPEG", mode="I", fps=fps, codec="libx264", pixelformat="yuv420p",
                                macro_block_size=1, quality=7, ffmpeg_log_level="error") as w:
            for f in frames:
                w.append_data(f)  # type: ignore[attr-defined]
    elif fmt == "gif":
        frames = list(frames)
        import imageio.v3 as iio

        iio.imwrite(path, np.stack(frames), extension=".gif", duration=1000.0 / fps, loop=0)
    else:
        raise VideoError(f"video format {fmt!r}: expected one of {FORMATS}")
    return path


def render_videos(result: "ExperimentResult", out: str | Path, fmt: str = "mp4", fps: float = DEFAULT_FPS,
                  resolution: str | Sequence[int] = DEFAULT_RESOLUTION) -> list[Path]:
    """``out/<slug>/run.<fmt>`` for every controller of a safety experiment's result; the paths."""
    from .experiment_files import slug

    size = check_options(fmt, fps, resolution)
    try:
        run = RecordedRun.from_result(result)
    except RunDirError as exc:
        raise VideoError(str(exc)) from None
    out = Path(out)
    written = []
    for c in run.controllers:
        folder = out / slug(c.label)
        folder.mkdir(parents=True, exist_ok=True)
        frames = render_frames(run.spec, run.urdf, run.recorders[c.label], c, fps, size)
        written.append(write_video(frames, folder / f"run.{fmt}", fmt, fps))
    return written
