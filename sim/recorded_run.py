"""A safety experiment's recorded runs, read back and replayed: what videos and replays are made of.

:class:`RecordedRun` holds what a run recorded: the experiment (its spec), the robot's URDF export
and one :class:`~sim.recorder.Recorder` per controller. It comes from a run in memory
(:meth:`RecordedRun.from_result`: ``invariance run --video`` right after the run) or from a run
directory written by ``invariance run`` (:meth:`RecordedRun.load`: ``DIR/config.resolved.yaml``,
the ``DIR/*.urdf`` export, ``DIR/<controller slug>/timeseries.csv``; ``invariance replay DIR``).

:class:`Replayer` puts one controller's recorded states back into a fresh headless PyBullet
:class:`~sim.world.World` loaded from the same URDF, with the same objects: :meth:`Replayer.frame`
writes row k (the joint state ``q_i``, the object positions ``o_<object>_x|y|z``) into it and
returns a :class:`Frame`: the URDF link frames, the object positions, the control points (from the
robot model at the recorded q) and whether each is inside the danger region of an object, and the
closest-distance pairs (PyBullet's closest points, :meth:`sim.measurements.Measurer.distance`,
re-measured on the replayed state). ``sim.video`` renders it with PyBullet, ``sim.replay`` turns it
into a three.js animation; nothing here draws.

The danger region of a controller (:func:`danger_distance`) is the centre distance object-control
point below which it counts as in danger: hierarchical (``V_r = 1/‖x_c - x_o‖``) 1/v_danger;
velocity damper r_o + d_i; distance CBF r_o + d_safe; none for the other types.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from .errors import ExperimentError

if TYPE_CHECKING:
    from .experiment_config import ControllerSpec, ExperimentSpec
    from .experiment_result import ExperimentResult
    from .measurements import Distance
    from .recorder import Recorder

RESOLVED_CONFIG = "config.resolved.yaml"
TIMESERIES = "timeseries.csv"


class RunDirError(ExperimentError, ValueError):
    """A run directory that cannot be replayed (missing or unreadable files, not a safety experiment)."""


def frame_step(dt: float, fps: float) -> int:
    """Rows per frame: round(1/(fps·dt)), at least 1."""
    return max(1, int(round(1.0 / (fps * dt))))


def frame_indices(n_rows: int, dt: float, fps: float) -> np.ndarray:
    """The rows shown at ``fps`` frames per second: 0, k, 2k, ... < n_rows (:func:`frame_step`)."""
    return np.arange(0, n_rows, frame_step(dt, fps))


def danger_distance(c: "ControllerSpec", object_radius: float) -> float | None:
    """Centre distance object-control point below which the controller ``c`` is in danger (or None)."""
    if c.type == "hierarchical":
        return 1.0 / c.v_danger
    if c.type == "velocity_damper":
        return object_radius + c.velocity_damper.d_i
    if c.type == "distance_cbf":
        return object_radius + c.distance_cbf.d_safe
    return None


@dataclass
class RecordedRun:
    """A safety experiment as it was run: spec, the URDF PyBullet loaded, a recorder per controller label."""

    spec: "ExperimentSpec"
    urdf: Path
    recorders: dict[str, "Recorder"]
    folder: Path | None = None  # the run directory it was read from, if any

    @property
    def controllers(self) -> list["ControllerSpec"]:
        """The experiment's controllers that have a recording, in the experiment's order."""
        return [c for c in self.spec.controller_specs() if c.label in self.recorders]

    @classmethod
    def from_result(cls, result: "ExperimentResult") -> "RecordedRun":
        """The run of an :class:`~sim.experiment_result.ExperimentResult` (it must have been run with
        ``out=DIR``: the URDF export is one of its files)."""
        from .experiment_config import ExperimentSpec

        if result.kind != "safety" or not isinstance(result.spec, ExperimentSpec):
            raise RunDirError(f"videos and replays are made of safety experiments, not of kind {result.kind!r}")
        urdf = next((Path(p) for p in result.files if Path(p).suffix == ".urdf"), None)
        if urdf is None:
            raise RunDirError("the run's URDF export is not among its files (run with out=DIR)")
        return cls(result.spec, urdf, dict(result.recorders), result.out)

    @classmethod
    def load(cls, folder: str | Path) -> "RecordedRun":
        """The run written into ``folder`` by ``invariance run`` (see the module docstring)."""
        import yaml

        from .experiment_config import ExperimentSpec, validate_experiment
        from .experiment_files import slug
        from .recorder import Recorder

        folder = Path(folder)
        if not folder.is_dir():
            raise RunDirError(f"{folder}: no such run directory")
        config = folder / RESOLVED_CONFIG
        if not config.is_file():
            raise RunDirError(f"{folder}: not the output of `invariance run` (no {RESOLVED_CONFIG})")
        try:
            data = yaml.safe_load(config.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as exc:
            raise RunDirError(f"{config}: cannot be read: {' '.join(str(exc).split())}") from None
        if not isinstance(data, dict):
            raise RunDirError(f"{config}: expected a mapping")
        data = {k: v for k, v in data.items() if not k.endswith("_resolved")}  # what the run added
        spec = validate_experiment(data, where=lambda loc: f"{config}: field '{'.'.join(map(str, loc))}'")
        if not isinstance(spec, ExperimentSpec):
            raise RunDirError(f"{folder}: a run of kind {spec.kind!r}; only safety experiments are replayed")
        urdfs = sorted(folder.glob("*.urdf"))
        if len(urdfs) != 1:
            raise RunDirError(f"{folder}: expected the robot's URDF export (one *.urdf), found "
                              f"{[p.name for p in urdfs] or 'none'}")
        recorders = {}
        for c in spec.controller_specs():
            path = folder / slug(c.label) / TIMESERIES
            if not path.is_file():
                raise RunDirError(f"{folder}: controller {c.label!r} has no time series ({path} is missing)")
            try:
                recorders[c.label] = Recorder.from_csv(path, dt=spec.dt)
            except (OSError, ValueError) as exc:
                raise RunDirError(f"{path}: {exc}") from None
            missing = [k for k in ("t", "q_0") if k not in recorders[c.label].columns]
            if missing:
                raise RunDirError(f"{path}: no column {missing[0]!r}")
        return cls(spec, urdfs[0], recorders, folder)


@dataclass(frozen=True)
class Frame:
    """The replayed state of one recorded row (see :class:`Replayer`)."""

    row: int
    t: float
    q: np.ndarray
    link_positions: np.ndarray  # (n_links, 3): URDF link frames, in Replayer.link_names order
    link_rotations: np.ndarray  # (n_links, 3, 3)
    objects: dict[str, np.ndarray]  # object name -> centre
    points: np.ndarray  # (P, 3) control points
    in_danger: np.ndarray  # (P,) bool: inside some object's danger region
    distances: dict[str, "Distance"] = field(default_factory=dict)  # object name -> closest pair

    @property
    def min_distance(self) -> float:
        """The smallest robot-object distance (inf if none is within the measured range)."""
        return min((d.distance for d in self.distances.values()), default=np.inf)


class Replayer:
    """One controller's recording replayed in a headless PyBullet world (a context manager)."""

    def __init__(self, spec: "ExperimentSpec", urdf: str | Path, recorder: "Recorder", controller: "ControllerSpec"):
        from invariance.measures.control_points import ControlPoint, ControlPointSet
        from modules import assemble, lie

        from .measurements import Measurer
        from .runner import _build_objects, _q0
        from .world import World

        self.spec, self.controller, self.recorder = spec, controller, recorder
        self.base = lie.pose(spec.base_xyz, np.radians(spec.base_rpy_deg))
        self.robot = assemble(spec.robot, base_pose=self.base)
        model = self.robot.to_pinocchio()
        points = {p.name: ControlPoint(frame=p.frame, link=p.link, offset=p.offset, name=p.name)
                  for p in spec.control_points}
        self.point_names = list(points)
        self._cps = ControlPointSet(model, list(points.values()))
        self.q0 = _q0(spec, self.robot.dof)
        self.objects, _ = _build_objects(spec, model, points, self.q0)
        self.Q = recorder.matrix("q")
        a = recorder.arrays()
        self.t = a["t"] if "t" in a else np.arange(len(self.Q)) * spec.dt
        self.dt = recorder.dt or spec.dt
        n = len(self.Q)
        self.object_positions = {o.name: (np.stack([a[f"o_{o.name}_{x}"] for x in "xyz"], axis=1)
                                          if f"o_{o.name}_x" in a else np.full((n, 3), np.nan)) for o in self.objects}
        self.danger = {o.name: danger_distance(controller, o.radius) for o in self.objects}
        quat = lie.quaternion_from_matrix(self.base[:3, :3])
        self.world = World(urdf, base_position=self.base[:3, 3].tolist(), base_orientation=list(quat), dt=spec.dt,
                           q0=(self.Q[0] if n else self.q0).tolist())
        for o in self.objects:
            self.world.add_object(o)
        self.link_names = self.world.link_names
        self._measurer = Measurer(self.world, max_distance=spec.max_distance)

    def __len__(self) -> int:
        return len(self.Q)

    def __enter__(self) -> "Replayer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect the PyBullet world."""
        self.world.close()

    def frame_rows(self, fps: float) -> np.ndarray:
        """The rows shown at ``fps`` frames per second (:func:`frame_indices`)."""
        return frame_indices(len(self), self.dt, fps)

    def sweep(self, rows: Sequence[int] | np.ndarray, samples: int = 20) -> tuple[np.ndarray, float]:
        """Points (N, 3) of what the run sweeps (the link frames at about ``samples`` of ``rows``, the
        object paths ± their radius) and the robot's reach (the sum of the distances between
        consecutive link frames at q0): what a camera frames."""
        idx = np.asarray(rows, int)
        link_pts = []
        for k in idx[:: max(1, len(idx) // samples)]:
            self.world.reset(self.Q[k].tolist())
            link_pts.append(self.world.link_poses(self.link_names)[0])
        self.world.reset(self.q0.tolist())
        p = self.world.link_poses(self.link_names)[0]
        reach = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))) if len(p) > 1 else 0.0
        path = [x[np.all(np.isfinite(x), axis=1)] for x in self.object_positions.values()]
        extra = [x + s * o.radius for x, o in zip(path, self.objects) for s in (-1, 1)]
        cloud = np.vstack(link_pts + path + extra) if (link_pts or path) else np.zeros((0, 3))
        return cloud, reach

    def frame(self, k: int) -> Frame:
        """Write row ``k`` into the world and return what it shows."""
        from .bullet import pb

        w = self.world
        w.reset(self.Q[k].tolist())
        objects = {}
        for o in self.objects:
            pos = self.object_positions[o.name][k]
            objects[o.name] = pos
            if np.all(np.isfinite(pos)):
                pb.resetBasePositionAndOrientation(w.body_id(o.name), pos.tolist(), list(o.orientation),
                                                   physicsClientId=w.client)
        cp = self._cps.kinematics(self.Q[k]).positions if self.point_names else np.zeros((0, 3))
        bad = np.zeros(len(cp), bool)
        for name, r in self.danger.items():
            if r is not None and r > 0:
                bad |= np.linalg.norm(cp - objects[name], axis=1) < r
        pos, rot = w.link_poses(self.link_names)
        dists = {o.name: self._measurer.distance(o.name) for o in self.objects}
        return Frame(int(k), float(self.t[k]), self.Q[k].copy(), pos, rot, objects, cp, bad, dists)
