"""Schema of a sweep file ``configs/sweeps/<name>.yaml`` (validated with pydantic, strict).

A sweep draws scenarios from a distribution; scenario k is a pure function of (file, k)
(:mod:`sim.sweep_scenarios`) and is an ordinary safety experiment. The file holds:

- ``name``, ``description``, ``seed`` (the random stream of scenario k is
  ``numpy.random.default_rng([seed, k])``), ``scenarios`` (how many);
- ``base``: what every scenario shares, written as in an experiment file: ``duration`` (the
  longest a scenario runs; each runs until its objects arrive plus ``after_arrival``), ``dt``,
  ``max_distance``, ``control_points`` (e.g. ``{name: cp3, link: 3}``, ``{name: tool, frame:
  tool}``: the same points on every robot), ``controller_defaults`` and ``controllers``;
- ``axes``: what is drawn: ``robots`` (a list, or weights), ``start`` (uniform within the joint
  limits, a share ``near_singular``), ``objects`` (count, radius range, start margin), ``approach``
  (kinds with weights, start distance, speed, miss distance), ``sensing`` and ``actuation``
  (absent: ideal sensing, kinematic actuation; ``actuation.acceleration_limit``: the joints'
  acceleration capability for every controller, see :mod:`sim.world`) and ``controllers`` (a subset
  of the base's labels);
- ``report``: the speed bands of the slices and the initial distance below which a scenario is
  excluded (counted apart).

A range is ``[min, max]`` (min <= max); weights are non-negative with a positive sum. Errors name
the file, line and key (``approach.yaml:31: field 'axes.approach.speed': empty range: min 1.5 >
max 0.1``); the base is validated as an experiment on every robot of the axes (control points,
controllers, their parameters) when the file is loaded, before any simulation.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, get_args

from annotated_types import Ge, Gt, Le
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from modules.errors import InvarianceError
from modules.quantities import (
    MAX_DURATION,
    Duration,
    Finite,
    JointAcceleration,
    NonNegativeLength,
    PositiveLength,
    PositiveSpeed,
    StrictInt,
    TimeStep,
    non_finite,
)
from modules.yaml_lines import LocatedYaml, format_loc

from .errors import ExperimentError
from .experiment_config import ExperimentConfigError, validate_experiment
from .experiment_files import named_config_path

ApproachKind = Literal["singular", "point", "link", "crossing", "waypoints"]
APPROACH_KINDS: tuple[str, ...] = get_args(ApproachKind)
MODES = ("kinematic", "dynamic")
MAX_SCENARIOS = 10_000_000


class SweepConfigError(ExperimentError, ValueError):
    """A sweep file is invalid; the message names the file, line and key."""


def _ordered(value: tuple) -> tuple:
    lo, hi = value
    if lo > hi:
        raise ValueError(f"empty range: min {lo:g} > max {hi:g}")
    return value


def _weights(value: dict) -> dict:
    if not value:
        raise ValueError("empty: give at least one entry with a positive weight")
    if not sum(value.values()) > 0:
        raise ValueError(f"the weights sum to 0: give at least one a positive weight (value: {value})")
    return value


Share = Annotated[Finite, Ge(0), Le(1)]
Weight = Annotated[Finite, Ge(0), Le(1e6)]
Hz = Annotated[Finite, Gt(0), Le(1e6)]
Seconds = Annotated[Finite, Ge(0), Le(MAX_DURATION)]
LengthRange = Annotated[tuple[NonNegativeLength, NonNegativeLength], AfterValidator(_ordered)]
PositiveLengthRange = Annotated[tuple[PositiveLength, PositiveLength], AfterValidator(_ordered)]
SpeedRange = Annotated[tuple[PositiveSpeed, PositiveSpeed], AfterValidator(_ordered)]
HzRange = Annotated[tuple[Hz, Hz], AfterValidator(_ordered)]
SecondsRange = Annotated[tuple[Seconds, Seconds], AfterValidator(_ordered)]
CountRange = Annotated[tuple[Annotated[StrictInt, Ge(1), Le(16)], Annotated[StrictInt, Ge(1), Le(16)]],
                       AfterValidator(_ordered)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SweepBase(_Strict):
    """What every scenario shares (experiment keys; ``duration`` is the longest a scenario runs)."""

    duration: Duration
    after_arrival: Seconds = 0.5  # each scenario runs until its objects arrive + this, at most duration
    dt: TimeStep = 1e-3
    max_distance: PositiveLength = 1.0
    control_points: list[dict] = Field(min_length=1)
    controller_defaults: dict = Field(default_factory=dict)
    controllers: list[dict] = Field(min_length=1)


class StartAxis(_Strict):
    """Start configurations: uniform within the joint limits; a share ``near_singular`` is moved to
    the configuration that minimises the smallest singular value of a control point's Jacobian
    along each joint in turn, then perturbed by N(0, ``perturb_deg``) per joint."""

    near_singular: Share = 0.3
    perturb_deg: Annotated[Finite, Ge(0), Le(45)] = 3.0
    scan_steps: Annotated[StrictInt, Ge(8), Le(3600)] = 72  # grid of each joint's scan


class ObjectsAxis(_Strict):
    """Objects: how many (``[min, max]``), their radius range [m], and the start margin [m]: an object
    never starts within radius + margin of the segments between the arm's link origins."""

    count: CountRange = (1, 1)
    radius: PositiveLengthRange = (0.03, 0.08)
    margin: NonNegativeLength = 0.1


class ApproachAxis(_Strict):
    """How objects come: kinds with weights, start distance [m], speed [m/s], miss distance [m]
    (crossing and waypoints: how far from the arm's skeleton the path passes)."""

    kinds: Annotated[dict[ApproachKind, Weight], AfterValidator(_weights)] = Field(
        default_factory=lambda: {k: 1.0 for k in get_args(ApproachKind)})
    distance: PositiveLengthRange = (0.35, 0.8)
    speed: SpeedRange = (0.1, 1.5)
    miss: LengthRange = (0.0, 0.15)


class SensingAxis(_Strict):
    """What the controllers see of the objects: a share ``ideal`` (the truth), the others sampled at
    ``rate`` [Hz] with ``latency`` [s] and position noise σ ``noise`` [m per axis]."""

    ideal: Share = 0.25
    rate: HzRange = (30.0, 1000.0)
    latency: SecondsRange = (0.0, 0.05)
    noise: LengthRange = (0.0, 0.005)


class ActuationAxis(_Strict):
    """Kinematic (commanded motion followed exactly) or dynamic (PyBullet torque control through the
    joint PID, rotors emulated) with weights; the dynamic mode's PID rate [Hz] (a whole multiple of
    1/dt) and closed-loop bandwidth [Hz] (None: the PID design's default); the joints' acceleration
    capability [rad/s²] in either mode, the same for every controller (None: unlimited; the
    experiment's ``acceleration_limit``)."""

    kinematic: Weight = 1.0
    dynamic: Weight = 0.0
    pid_rate: Hz = 4000.0
    bandwidth: Optional[Hz] = None
    acceleration_limit: Optional[JointAcceleration] = None

    @model_validator(mode="after")
    def _some(self):
        if not self.kinematic + self.dynamic > 0:
            raise ValueError("kinematic and dynamic weights sum to 0")
        return self


def _robots(value: Any) -> Any:
    if isinstance(value, list):
        if len(set(value)) != len(value):
            raise ValueError(f"a robot is listed twice: {value}")
        return {name: 1.0 for name in value}
    return value


class Axes(_Strict):
    """The axes a scenario is drawn from (module docstring)."""

    robots: Annotated[dict[str, Weight], AfterValidator(_weights)]
    start: StartAxis = Field(default_factory=StartAxis)
    objects: ObjectsAxis = Field(default_factory=ObjectsAxis)
    approach: ApproachAxis = Field(default_factory=ApproachAxis)
    sensing: Optional[SensingAxis] = None  # None: the controllers see the truth
    actuation: Optional[ActuationAxis] = None  # None: kinematic
    controllers: Optional[list[str]] = Field(default=None, min_length=1)  # labels of base.controllers

    @field_validator("robots", mode="before")
    @classmethod
    def _robot_list(cls, value):
        return _robots(value)


class ReportSpec(_Strict):
    """The report's slices: speed band edges [m/s], increasing; scenarios whose measured initial
    distance is below ``min_initial_distance`` [m] are excluded (counted apart)."""

    speed_bands: list[PositiveSpeed] = Field(default_factory=lambda: [0.4, 0.7])
    min_initial_distance: NonNegativeLength = 0.02

    @field_validator("speed_bands")
    @classmethod
    def _increasing(cls, edges):
        if any(b <= a for a, b in zip(edges, edges[1:])):
            raise ValueError(f"speed band edges must increase (value: {edges})")
        return edges


class SweepSpec(_Strict):
    """A sweep file (module docstring)."""

    name: str = Field(min_length=1)
    description: str = ""
    seed: Annotated[StrictInt, Ge(0), Le(2**63 - 1)] = 0
    scenarios: Annotated[StrictInt, Ge(1), Le(MAX_SCENARIOS)]
    base: SweepBase
    axes: Axes
    report: ReportSpec = Field(default_factory=ReportSpec)

    def controller_entries(self) -> list[dict]:
        """The base's controller entries the sweep compares (``axes.controllers``: a subset, in the
        base's order)."""
        chosen = self.axes.controllers
        return [c for c in self.base.controllers if chosen is None or c.get("label") in chosen]

    def labels(self) -> list[str]:
        """The labels of the compared controllers."""
        return [str(c.get("label")) for c in self.controller_entries()]

    def speed_band(self, speed: float) -> str:
        """The speed band label of ``speed`` (``<0.4``, ``0.4-0.7``, ``>=0.7`` for edges 0.4, 0.7)."""
        edges = self.report.speed_bands
        if not edges:
            return "all"
        if speed < edges[0]:
            return f"<{edges[0]:g}"
        for a, b in zip(edges, edges[1:]):
            if a <= speed < b:
                return f"{a:g}-{b:g}"
        return f">={edges[-1]:g}"

    def speed_bands(self) -> list[str]:
        """Every speed band label, slowest first."""
        edges = self.report.speed_bands
        if not edges:
            return ["all"]
        return [f"<{edges[0]:g}"] + [f"{a:g}-{b:g}" for a, b in zip(edges, edges[1:])] + [f">={edges[-1]:g}"]


@dataclass(frozen=True)
class Sweep:
    """A loaded sweep: the validated spec, its plain data, the file and the SHA-256 of its text."""

    spec: SweepSpec
    data: dict
    path: Path | None
    sha256: str

    @property
    def name(self) -> str:
        """The sweep's name."""
        return self.spec.name


def sweep_path(name_or_path: str | Path) -> Path:
    """The file of a sweep name (``configs/sweeps/<name>.yaml`` or the user's) or a path; an
    unknown name raises :class:`SweepConfigError` with the closest names."""
    return named_config_path("sweeps", name_or_path, "sweep", SweepConfigError)


def _message(err: Any) -> str:
    loc = tuple(err["loc"])
    if err["type"] == "extra_forbidden":
        if loc[:1] == ("axes",) and len(loc) == 2:
            return f"unknown axis {loc[-1]!r}; known: {', '.join(Axes.model_fields)}"
        return f"unknown key {loc[-1]!r}"
    if err["type"] == "literal_error" and loc[-1:] == ("[key]",):
        return f"unknown approach kind; known: {', '.join(APPROACH_KINDS)}"
    msg = str(err["msg"])
    return msg.removeprefix("Value error, ")


def _loc(loc: tuple) -> tuple:
    """pydantic's location as a key path (its ``[key]`` marker and union tags dropped)."""
    return tuple(p for p in loc if p not in ("[key]", "function-after[_ordered(), tuple[float, float]]")
                 and not (isinstance(p, str) and p.startswith(("function-", "dict[", "list["))))


def validate_sweep(data: Any, where=None, check_robots: bool = True) -> SweepSpec:
    """The :class:`SweepSpec` of plain ``data``; errors located with ``where(loc)``. With
    `check_robots`, the base is validated as an experiment on every robot of ``axes.robots``."""
    where = where or (lambda loc: f"field '{format_loc(loc)}'")
    if not isinstance(data, dict):
        raise SweepConfigError(f"{where(())}: a sweep must be a mapping (value: {type(data).__name__})")
    bad = non_finite(data)
    if bad is not None:
        raise SweepConfigError(f"{where(bad)}: Input should be a finite number")
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        raise SweepConfigError(f"{where(_loc(tuple(err['loc'])))}: {_message(err)} "
                               f"(value: {err.get('input')!r})") from None
    labels = [str(c.get("label")) for c in spec.base.controllers]
    for i, label in enumerate(spec.axes.controllers or []):
        if label not in labels:
            raise SweepConfigError(f"{where(('axes', 'controllers', i))}: unknown controller label {label!r}; "
                                   f"the base's controllers: {labels}")
    if check_robots:
        for robot in spec.axes.robots:
            _check_base(spec, robot, where)
    return spec


def _check_base(spec: SweepSpec, robot_name: str, where) -> None:
    """The base as an experiment on ``robot_name``: control points, controllers, their parameters."""
    import numpy as np

    from .sweep_geometry import robot_model

    try:
        robot, _ = robot_model(robot_name)
    except InvarianceError as exc:
        raise SweepConfigError(f"{where(('axes', 'robots', robot_name))}: {exc}") from None
    base = spec.base
    trial = {"name": f"{spec.name}_check", "robot": robot_name, "duration": base.duration, "dt": base.dt,
             "max_distance": base.max_distance,
             "q0": ((robot.lower_limits + robot.upper_limits) / 2).tolist() if np.all(
                 np.isfinite(robot.lower_limits + robot.upper_limits)) else None,
             "control_points": base.control_points, "controller_defaults": base.controller_defaults,
             "controllers": base.controllers}

    def located(loc: tuple) -> str:
        if loc[:1] == ("robot",):
            return f"{where(('axes', 'robots', robot_name))} (robot {robot_name!r})"
        return f"{where(('base',) + tuple(loc))} (on robot {robot_name!r})"

    try:
        validate_experiment(trial, located)
    except ExperimentConfigError as exc:
        raise SweepConfigError(str(exc)) from None


def load_sweep(name_or_path: str | Path) -> Sweep:
    """A sweep file (a shipped or user name, or a path), validated (module docstring)."""
    path = sweep_path(name_or_path)
    if not path.is_file():
        raise SweepConfigError(f"{path}: no such sweep file")
    raw = path.read_bytes()
    doc = LocatedYaml.from_file(path)
    spec = validate_sweep(doc.data, doc.where)
    return Sweep(spec, doc.data, path, hashlib.sha256(raw).hexdigest())


def sweep_from_data(data: dict, check_robots: bool = False) -> Sweep:
    """A sweep from plain data (what a worker receives); its hash is that of the data's canonical JSON."""
    import json

    spec = validate_sweep(data, check_robots=check_robots)
    text = json.dumps(data, sort_keys=True, default=str).encode()
    return Sweep(spec, data, None, hashlib.sha256(text).hexdigest())


