"""Schema of an experiment file ``configs/experiments/<name>.yaml`` (validated with pydantic).

Every file is one :data:`ExperimentFile`: a union discriminated by its top-level ``kind``:

- ``kind: safety`` (the default when ``kind`` is absent), :class:`ExperimentSpec`: the robot,
  base pose, initial configuration, control points, objects and their trajectories, the
  controllers to compare (run side by side, plotted on the same axes), the duration and the plots;
- ``kind: ik | cartesian | tracking | admittance``: a motion-generation or joint-control task
  (:class:`IKExperiment`, ...), its parameters under ``params`` (:class:`IKTask`,
  :class:`CartesianTask`, :class:`TrackingTask`, :class:`AdmittanceTask`).

``task:`` is accepted for ``kind:`` (the key of older task files). ``--set key=value``
overrides any key (dotted path, YAML value); errors name file, line and key, or the override
(``--set duration=abc: field 'duration': Input should be a valid number``).

Every number is finite and within the physical range of its unit (:mod:`modules.quantities`:
``dt`` in [1e-5, 0.1] s, ``duration`` in (0, 3600] s, positions within 100 m, ...), never a
boolean; names (control points, objects, controller labels) are unique; the robot, its joint
count, the control points' links and frames are checked when the file is loaded, before any
simulation.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated, Any, Callable, Literal, Optional, Union

from annotated_types import Ge, Gt, Le, Lt
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    TypeAdapter,
    ValidationError,
    field_validator,
    model_validator,
)

from modules.errors import InvarianceError
from modules.quantities import (
    MAX_COUNT,
    MAX_DURATION,
    MAX_GAIN,
    AngleDeg,
    AngleRad,
    Duration,
    Finite,
    Gain,
    JointAcceleration,
    Length,
    NonNegativeLength,
    Position3,
    PositiveGain,
    PositiveLength,
    PositiveMass,
    PositiveSpeed,
    RpyDeg,
    Size3,
    Speed,
    StartTime,
    StrictInt,
    TimeStep,
    non_finite,
)
from modules.yaml_lines import LocatedYaml, YamlSyntaxError, format_loc, load_yaml_text

from .errors import ExperimentError

Vec3 = tuple[Length, Length, Length]  # a direction or offset [m]


def _not_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number")
    return value


Threshold = Annotated[Finite, Ge(-MAX_GAIN), Le(MAX_GAIN)]
StrictBool = Annotated[bool, Field(strict=True)]


class ExperimentConfigError(ExperimentError, ValueError):
    """An experiment file is invalid; the message names the file, line and key."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _Open(BaseModel):
    """Known keys typed; other keys passed on as given (to a constructor that checks them), but
    every number among them must be finite."""

    model_config = ConfigDict(extra="allow")

    @model_validator(mode="after")
    def _finite_extras(self):
        for key, value in (self.model_extra or {}).items():
            bad = non_finite(value)
            if bad is not None:
                raise ValueError(f"'{format_loc((key,) + bad)}' must be a finite number (value: {value!r})")
        return self


class ControlPointSpec(_Strict):
    """A named control point: exactly one of a 1-based link index or a frame name, plus an offset in it."""

    name: str
    link: Optional[Annotated[StrictInt, Ge(1), Le(10_000)]] = Field(
        default=None, description="1-based link index (link moved by joint i)")
    frame: Optional[str] = None
    offset: Position3 = (0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _one(self):
        if (self.link is None) == (self.frame is None):
            raise ValueError("give exactly one of link or frame")
        return self


class StaticTraj(_Strict):
    """A trajectory at rest at ``position`` (:class:`sim.objects.Static`)."""

    kind: Literal["static"]
    position: Position3


class LineTraj(_Strict):
    """A straight-line trajectory from ``start`` along ``direction`` at ``speed`` (:class:`sim.objects.Line`)."""

    kind: Literal["line"]
    start: Position3
    direction: Vec3
    speed: Speed
    t_start: StartTime = 0.0


class ApproachTraj(_Strict):
    """An approach toward a world point or a control point at ``speed`` (:class:`sim.objects.Approach`)."""

    kind: Literal["approach"]
    start: Optional[Position3] = None  # world start, or
    start_offset: Optional[Position3] = None  # start = target + start_offset
    target: Union[Position3, str]  # a world point or a control point name (its position at t = 0)
    speed: PositiveSpeed
    stop_distance: NonNegativeLength = 0.0
    t_start: StartTime = 0.0


class SingularApproachTraj(_Strict):
    """Start on the singular direction u_m (smallest eigenvalue of A) of a control point at q0, at
    ``distance``, and approach the point's initial position at ``speed`` (the scenario of Fig. 1.2).
    ``axis: major`` uses the most mobile direction u1 instead (a safe approach)."""

    kind: Literal["singular_approach"]
    axis: Literal["singular", "major"] = "singular"
    point: str
    distance: PositiveLength
    speed: Speed
    weight: Literal["kinematic", "dynamic"] = "kinematic"
    sign: Annotated[Literal[1, -1], BeforeValidator(_not_bool)] = 1
    hint: Optional[Vec3] = None  # pick the sign of u_m pointing along this world vector
    stop_distance: NonNegativeLength = 0.0
    # keep going past the point's initial position at the same velocity (a straight line through it,
    # the object of Fig. 5.4 that pushes the arm to the end of its retreat and passes): no stop_distance then
    pass_through: StrictBool = False
    t_start: StartTime = 0.0

    @model_validator(mode="after")
    def _through_or_stop(self):
        if self.pass_through and self.stop_distance:
            raise _located_error(("stop_distance",), "an object with pass_through: true does not stop: "
                                 "remove stop_distance or pass_through", None)
        return self


class WaypointsTraj(_Strict):
    """A trajectory through waypoints at ``speed``, optionally smooth (:class:`sim.objects.Waypoints`)."""

    kind: Literal["waypoints"]
    points: list[Position3] = Field(min_length=2)
    speed: PositiveSpeed
    smooth: StrictBool = False
    t_start: StartTime = 0.0


Trajectory = Annotated[Union[StaticTraj, LineTraj, ApproachTraj, SingularApproachTraj, WaypointsTraj],
                       Field(discriminator="kind")]


class ObjectSpec(_Strict):
    """An object: its name, shape (sphere or box, with radius or size; or a capsule, e.g. a forearm:
    ``radius``, segment ``length`` and ``axis``, default z, :class:`sim.objects.Capsule`) and trajectory."""

    name: str
    shape: Literal["sphere", "box", "capsule"] = "sphere"
    radius: PositiveLength = 0.05
    size: Optional[Size3] = None
    length: Optional[PositiveLength] = None  # capsule only: the length of its segment [m]
    axis: Optional[Vec3] = None  # capsule only: the direction of its segment (world frame), default (0, 0, 1)
    trajectory: Trajectory

    @model_validator(mode="after")
    def _capsule_keys(self):
        if self.shape == "capsule":
            if self.length is None:
                raise _located_error(("length",), "a capsule needs its length", None)
            if self.axis is not None and not any(self.axis):
                raise _located_error(("axis",), "the axis of a capsule must be non-zero", list(self.axis))
        else:
            for key in ("length", "axis"):
                if getattr(self, key) is not None:
                    raise _located_error((key,), f"{key} is a key of a capsule, not of a {self.shape}",
                                         getattr(self, key))
        return self


class NominalSpec(_Strict):
    """The nominal task of a hierarchical controller: hold a joint goal (default q0) at a gain, or none."""

    kind: Literal["joint", "none"] = "joint"
    goal: Union[Literal["q0"], list[AngleRad]] = "q0"
    gain: Gain = 1.0
    max_speed: Optional[Annotated[Finite, Gt(0), Le(1e3)]] = None


class LambdaTarget(_Strict):
    """λ_tar = factor · sup λ1 over ``samples`` random configurations (the λ_tar search)."""

    factor: Annotated[Finite, Gt(1.0), Le(1e3)] = 1.2
    samples: Annotated[StrictInt, Ge(10), Le(MAX_COUNT)] = 2000


class RelativeThreshold(_Strict):
    """μ_threshold = factor · sqrt(sup λ1) per control point (sup from the λ_tar search)."""

    factor: Annotated[Finite, Gt(0), Lt(1)]


# ---- the ``invariance:`` entry of a controller (chapter 5; built by invariance.control.invariance_config)
class PreparatorySpec(_Strict):
    """The preparatory constraint (5.3.23) of a repulsive constraint (the arguments of
    :class:`invariance.constraints.preparatory.PreparatoryConstraint`)."""

    k: Gain = 1.0
    # a number, one per control point (per link with whole_body), or {factor, samples}: factor · sup λ1 of
    # each control point (each link with whole_body), resolved by the runner
    lam_tar: Union[PositiveGain, LambdaTarget, list[PositiveGain]] = 1.0
    threshold: Threshold = 0.5
    weight: Literal["kinematic", "dynamic"] = "kinematic"
    name: Optional[str] = None


def _check_keys(owner: str, given, allowed) -> None:
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise ValueError(f"{owner}: unknown key(s) {unknown}; known: {sorted(allowed)}")


class ConstraintEntry(_Open):
    """One constraint: ``type`` and its parameters (the parameters of its factory; their values
    are checked by the factory when built)."""

    @model_validator(mode="after")
    def _known(self):
        import inspect

        from invariance.constraints.danger_fields import FIELDS
        from invariance.constraints.joint_limits import joint_position_limits, joint_velocity_limits

        factories = {**FIELDS, "joint_position_limits": joint_position_limits,
                     "joint_velocity_limits": joint_velocity_limits}
        if self.type not in factories:
            raise ValueError(f"unknown constraint type {self.type!r}; known: {sorted(factories)}")
        params = set(inspect.signature(factories[self.type]).parameters)
        given = {k for k, v in self if v is not None} | set(self.model_extra or {})
        _check_keys(f"constraint {self.type!r}", given - {"type", "points", "objects", "preparatory"}, params)
        return self

    type: str
    preparatory: Optional[PreparatorySpec] = None
    k: Optional[Gain] = None
    k1: Optional[Gain] = None
    k2: Optional[Gain] = None
    gamma: Optional[Gain] = None
    eps: Optional[Gain] = None
    v0: Optional[Gain] = None
    T: Optional[Annotated[Finite, Gt(0), Le(MAX_DURATION)]] = None
    threshold: Optional[Threshold] = None
    lower: Optional[list[Finite]] = None
    upper: Optional[list[Finite]] = None
    vmax: Optional[list[PositiveGain]] = None


class InvarianceSettingsSpec(_Open):
    """:class:`invariance.control.invariance_control.InvarianceSettings` as written in a file."""

    solver: str = "daqp"
    socp_solver: str = "analytic"
    accel_lower: Optional[Union[Threshold, list[Threshold]]] = None
    accel_upper: Optional[Union[Threshold, list[Threshold]]] = None
    use_preparatory: StrictBool = True
    socp_keep_repulsive: StrictBool = True
    socp_radius: PositiveGain = 10.0
    prep_violation_tol: Gain = 0.05
    prep_horizon: Union[Literal["auto"], Gain] = "auto"
    zero_row_tol: Annotated[Finite, Ge(0), Le(1.0)] = 1e-9
    brake_gain: Gain = 10.0
    input: Literal["acceleration", "torque"] = "acceleration"
    sampled_margin: StrictBool = False
    compiled_decision: StrictBool = True
    joint_limit_weights: StrictBool = True

    @model_validator(mode="after")
    def _known(self):
        import dataclasses

        from invariance.control.invariance_control import InvarianceSettings

        _check_keys("controller", set(self.model_fields_set) | set(self.model_extra or {}),
                    [f.name for f in dataclasses.fields(InvarianceSettings)])
        return self


class InvarianceNominalSpec(_Open):
    """The PD nominal of an invariance controller (``q_ref: q0`` is the initial configuration)."""

    type: Literal["pd"] = "pd"
    q_ref: Union[Literal["q0"], list[AngleRad]] = "q0"
    kp: Gain = 25.0
    kd: Gain = 10.0

    @model_validator(mode="after")
    def _known(self):
        _check_keys("nominal", set(self.model_fields_set) | set(self.model_extra or {}), ["type", "q_ref", "kp", "kd"])
        return self


class InvarianceSpec(_Strict):
    """The ``invariance:`` mapping of a controller of type invariance (validated at load time)."""

    constraints: list[ConstraintEntry] = Field(default_factory=list)
    # [s] the objects' predicted copies whose rows the set also holds (invariance.constraints.lookahead);
    # absent: its DEFAULT_LOOKAHEAD, []: none (the thesis's rows)
    lookahead: Optional[list[Annotated[Finite, Gt(0), Le(MAX_DURATION)]]] = None
    # the copies sweep the object's path up to each look-ahead time (a segment, a capsule on the whole
    # body) instead of standing at its end; absent: DEFAULT_SWEPT (invariance.constraints.lookahead)
    swept: Optional[bool] = None
    controller: InvarianceSettingsSpec = Field(default_factory=InvarianceSettingsSpec)
    nominal: InvarianceNominalSpec = Field(default_factory=InvarianceNominalSpec)

    @model_validator(mode="after")
    def _distinct(self):
        if self.lookahead is not None and len(set(self.lookahead)) != len(self.lookahead):
            raise ValueError(f"lookahead: the times must be distinct, got {self.lookahead}")
        return self


class VelocityDamperSpec(_Strict):
    """``type: velocity_damper`` (:mod:`invariance.control.baselines.velocity_damper`): influence and
    stopping distances d_i > d_s [m], gain ξ [m/s], slack weights ρ (quadratic) and ρ₁ (linear)."""

    d_i: float = Field(default=0.3, gt=0, allow_inf_nan=False)
    d_s: float = Field(default=0.05, gt=0, allow_inf_nan=False)
    xi: float = Field(default=1.0, gt=0, allow_inf_nan=False)
    rho: float = Field(default=1e4, gt=0, allow_inf_nan=False)
    rho_linear: float = Field(default=1e4, ge=0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _distances(self):
        if not self.d_i > self.d_s:
            raise ValueError(f"d_i ({self.d_i}) must exceed d_s ({self.d_s})")
        return self


class DistanceCBFSpec(_Strict):
    """``type: distance_cbf`` (:mod:`invariance.control.baselines.distance_cbf`): h = d - d_safe [m],
    ḣ ≥ -α h (α [1/s]), slack weights ρ (quadratic) and ρ₁ (linear)."""

    d_safe: float = Field(default=0.05, gt=0, allow_inf_nan=False)
    alpha: float = Field(default=5.0, gt=0, allow_inf_nan=False)
    rho: float = Field(default=1e4, gt=0, allow_inf_nan=False)
    rho_linear: float = Field(default=1e4, ge=0, allow_inf_nan=False)


WHOLE_BODY_TYPES = ("hierarchical", "invariance", "velocity_damper", "distance_cbf")  # with ``whole_body: true``


class ControllerSpec(_Strict):
    """One controller of a safety experiment: its type, potential, weight, gains, thresholds, λ_tar."""

    label: str = Field(min_length=1)
    type: Literal["hierarchical", "preparatory", "invariance", "velocity_damper", "distance_cbf"] = "hierarchical"
    potential: Optional[str] = "psd_distance"
    weight: Literal["kinematic", "dynamic"] = "kinematic"
    k_r: Gain = 1.0
    k_p: Gain = 1.0
    v_danger: PositiveGain = 4.0
    v_emergency: PositiveGain = 8.0
    mu_threshold: Union[Gain, RelativeThreshold] = 0.3
    lam_tar: Union[LambdaTarget, PositiveGain, list[PositiveGain]] = LambdaTarget()
    k: Gain = 1.0
    gamma: PositiveGain = 0.5
    direction: Optional[list[Length]] = None  # preparatory: constant u_tar (else from the objects)
    selection: Optional[list[list[Length]]] = None  # preparatory: Φ rows on (ω, v), e.g. planar (x, y)
    nominal: NominalSpec = NominalSpec()
    invariance: dict = Field(default_factory=dict)  # type invariance: constraints, controller, nominal
    velocity_damper: VelocityDamperSpec = Field(default_factory=VelocityDamperSpec)  # type velocity_damper
    distance_cbf: DistanceCBFSpec = Field(default_factory=DistanceCBFSpec)  # type distance_cbf
    # whole-body coverage (WHOLE_BODY_TYPES): every link's closest point to every object
    # (invariance.measures.whole_body) instead of the control points; for hierarchical and the baselines the
    # distances are then surface to surface, for invariance x runs from the object's centre to the link's point
    # (invariance.control.whole_body_invariance)
    whole_body: StrictBool = False
    color: Optional[str] = None

    @model_validator(mode="after")
    def _whole_body_types(self):
        if self.whole_body and self.type not in WHOLE_BODY_TYPES:
            raise ValueError(f"whole_body: not available for a controller of type {self.type!r} "
                             f"(available for {', '.join(WHOLE_BODY_TYPES)})")
        return self

    @field_validator("potential")
    @classmethod
    def _known_potential(cls, name):
        from invariance.measures.potentials import POTENTIALS

        if name is not None and name not in POTENTIALS:
            raise ValueError(f"unknown potential; known: {sorted(POTENTIALS)}")
        return name


class ActuationSpec(_Strict):
    """``actuation:`` of a ``mode: dynamic`` safety experiment (:mod:`sim.joint_control.servo`): the joint PID
    (:class:`invariance.control.joint.pid.JointPID`, gains from
    :func:`invariance.control.joint.gains.tune_pid`) runs, with the physics, at ``pid_rate`` [Hz], a
    whole multiple of the control rate 1/dt; ``bandwidth`` [Hz] is the PID design's closed-loop
    bandwidth (None: tune_pid's default, 10 Hz); ``feedforward``: the model torque added to the
    PID's (gravity g(q_r) by default; inverse dynamics along the reference; none)."""

    pid_rate: Annotated[Finite, Gt(0), Le(1e6)] = 4000.0
    bandwidth: Optional[Annotated[Finite, Gt(0), Le(1e4)]] = None
    feedforward: Literal["none", "gravity", "inverse_dynamics"] = "gravity"


class SensingSpec(_Strict):
    """``sensing:`` of a safety experiment (:mod:`sim.sensing`): the controllers see each object as
    a sensor sampling at ``rate`` [Hz] (30 .. 1/dt), delivering ``latency`` [s] later, with zero-mean
    Gaussian position noise of σ = ``noise`` [m] per axis drawn from ``seed``; absent: ideal sensing.
    ``filter``: ``kalman`` (default; :mod:`invariance.tracking`: a constant-velocity Kalman filter
    told σ, predicting to the control instant, the objects' radius grown to hold the true position with
    probability ``confidence``; ``accel`` [m/s²] and ``max_speed`` [m/s] are the objects' largest) or
    ``difference`` (the raw samples, the velocity differenced)."""

    rate: Annotated[Finite, Ge(30.0), Le(1e6)] = 1000.0
    latency: Annotated[Finite, Ge(0.0), Le(0.5)] = 0.0
    noise: Annotated[Finite, Ge(0.0), Le(0.1)] = 0.0
    seed: Annotated[StrictInt, Ge(0), Le(2**32 - 1)] = 0
    filter: Literal["kalman", "difference"] = "kalman"
    accel: Annotated[Finite, Gt(0.0), Le(1e3)] = 10.0
    max_speed: Annotated[Finite, Gt(0.0), Le(100.0)] = 2.0
    confidence: Annotated[Finite, Ge(0.0), Lt(1.0)] = 0.99


def _located_error(loc: tuple, message: str, value: Any) -> ValidationError:
    """A validation error at ``loc`` (relative to the model raising it) for a check that needs
    several fields: pydantic prefixes the model's own location, so the message names the key."""
    from pydantic_core import InitErrorDetails, PydanticCustomError

    return ValidationError.from_exception_data("ExperimentSpec", [InitErrorDetails(
        type=PydanticCustomError("value_error", message), loc=loc, input=value)])


class ExperimentSpec(_Strict):
    """A safety experiment (``kind: safety``, the default): controllers compared around objects.

    ``mode: kinematic`` (default): the commanded motion is followed exactly. ``mode: dynamic``: the
    command becomes a joint reference tracked by the model-based joint PID through PyBullet torque
    control with the rotor inertia emulated (``actuation:``, :class:`ActuationSpec`; only with
    ``mode: dynamic``). ``acceleration_limit`` [rad/s²]: the joints' acceleration capability, for
    every controller and either command (velocity commands ramped at it; None: unlimited).
    ``sensing:`` (:class:`SensingSpec`): what the controllers see of the objects; the world, the
    recording and the metrics use the truth."""

    kind: Literal["safety"] = "safety"
    name: str
    description: str = ""
    thesis: str = ""
    robot: str
    base_xyz: Position3 = (0.0, 0.0, 0.0)
    base_rpy_deg: RpyDeg = (0.0, 0.0, 0.0)
    q0: Optional[list[AngleRad]] = None
    q0_deg: Optional[list[AngleDeg]] = None
    duration: Duration
    dt: TimeStep = 1e-3
    mode: Literal["kinematic", "dynamic"] = "kinematic"
    # [rad/s²] every joint's acceleration capability, the same for every controller: an acceleration
    # command is clipped to it, a velocity command ramped at it (sim.world); None: unlimited (a velocity
    # command is then followed within one step, as the thesis's velocity-level experiments assume)
    acceleration_limit: Optional[JointAcceleration] = None
    control_points: list[ControlPointSpec] = Field(min_length=1)
    focus_point: Optional[str] = None
    objects: list[ObjectSpec] = Field(default_factory=list)
    controller_defaults: dict = Field(default_factory=dict)
    controllers: list[dict] = Field(min_length=1)
    plots: list[Literal["mu", "V_r", "distance", "omega", "lambda1", "path", "mu_vs_distance", "joints",
                        "control_time", "h_r", "h_p", "mode"]] = ["mu", "V_r", "distance"]
    max_distance: PositiveLength = 1.0
    actuation: Optional[ActuationSpec] = None
    sensing: Optional[SensingSpec] = None

    @model_validator(mode="after")
    def _check(self):
        if self.q0 is not None and self.q0_deg is not None:
            raise ValueError("give q0 (rad) or q0_deg, not both")
        self._check_rates()
        names = [c.name for c in self.control_points]
        if len(set(names)) != len(names):
            raise ValueError(f"control point names must be unique: {names}")
        if self.focus_point is not None and self.focus_point not in names:
            raise ValueError(f"focus_point {self.focus_point!r} is not a control point ({names})")
        objects = [o.name for o in self.objects]
        if len(set(objects)) != len(objects):
            raise ValueError(f"object names must be unique: {objects}")
        for o in self.objects:
            tr = o.trajectory
            point = tr.point if tr.kind == "singular_approach" else getattr(tr, "target", None)
            if isinstance(point, str) and point not in names:
                raise ValueError(f"object {o.name!r}: unknown control point {point!r} (control points: {names})")
        return self

    def _check_rates(self) -> None:
        """actuation only with mode: dynamic; pid_rate a whole multiple of 1/dt; sensing.rate <= 1/dt."""
        control_rate = 1.0 / self.dt
        if self.actuation is not None:
            if self.mode != "dynamic":
                raise _located_error(("actuation",), f"actuation is only meaningful with mode: dynamic "
                                     f"(mode is {self.mode!r}): remove it or set mode: dynamic",
                                     self.actuation.model_dump())
            sub = self.actuation.pid_rate * self.dt
            if abs(sub - round(sub)) > 1e-9 * max(1.0, sub) or round(sub) < 1:
                raise _located_error(("actuation", "pid_rate"), f"pid_rate must be a whole multiple of the "
                                     f"control rate 1/dt = {control_rate:g} Hz (pid_rate·dt = {sub:g})",
                                     self.actuation.pid_rate)
        if self.sensing is not None and self.sensing.rate > control_rate * (1 + 1e-12):
            raise _located_error(("sensing", "rate"), f"the sensor rate must not exceed the control rate "
                                 f"1/dt = {control_rate:g} Hz", self.sensing.rate)

    def controller_specs(self, where: Callable[[tuple], str] | None = None) -> list[ControllerSpec]:
        """Every controller entry merged over ``controller_defaults`` and validated (with its
        ``invariance:`` mapping); errors are located with ``where(loc)`` (a key path of the file)."""
        where = where or _field
        out: list[ControllerSpec] = []
        labels: dict[str, int] = {}
        if self.controller_defaults:  # on their own too: a default every controller overrides is still read
            defaults = {"label": "controller_defaults", **self.controller_defaults}
            try:
                ControllerSpec.model_validate(defaults)
            except ValidationError as exc:
                err = _best_error(exc)
                loc = _data_loc(defaults, err["loc"], err["type"])
                raise ExperimentConfigError(f"{where(('controller_defaults',) + loc)}: {err['msg']} "
                                            f"(value: {err.get('input')!r})") from None
        for i, c in enumerate(self.controllers):
            merged = deep_merge(self.controller_defaults, c)
            try:
                spec = ControllerSpec.model_validate(merged)
            except ValidationError as exc:
                err = _best_error(exc)
                raise self._controller_error(i, c, _data_loc(merged, err["loc"], err["type"]), err,
                                             where) from None
            if spec.invariance:
                try:
                    InvarianceSpec.model_validate(spec.invariance)
                except ValidationError as exc:
                    err = _best_error(exc)
                    loc = ("invariance",) + _data_loc(spec.invariance, err["loc"], err["type"])
                    raise self._controller_error(i, c, loc, err, where) from None
            if spec.label in labels:
                raise ExperimentConfigError(f"{where(('controllers', i, 'label'))}: controller labels must be "
                                            f"unique: {spec.label!r} is also the label of "
                                            f"controllers[{labels[spec.label]}]")
            labels[spec.label] = i
            out.append(spec)
        return out

    def _controller_error(self, i: int, c: dict, loc: tuple, err: dict, where) -> "ExperimentConfigError":
        """The error of controllers[i] at `loc` (of the merged entry), located where it was written:
        in the entry itself or in ``controller_defaults``."""
        if _depth(c, loc) >= _depth(self.controller_defaults, loc):
            file_loc: tuple = ("controllers", i) + loc
        else:
            file_loc = ("controller_defaults",) + loc
        return ExperimentConfigError(f"{where(file_loc)}: controllers[{i}] ({c.get('label', '?')}): key "
                                     f"'{format_loc(loc)}': {err['msg']} (value: {err.get('input')!r})")


def deep_merge(base: dict, over: dict) -> dict:
    """``over`` on top of ``base``; nested mappings are merged key by key, everything else replaced."""
    out = dict(base)
    for k, v in over.items():
        out[k] = deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _best_error(exc: ValidationError) -> Any:
    """The most telling of pydantic's errors: a value error (finite, range, ...) before the type
    mismatches of the other members of a union."""
    errors = exc.errors()
    for err in errors:
        if not err["type"].endswith("_type") and err["type"] not in ("union_tag_invalid", "literal_error"):
            return err
    return errors[0]


def _step(node: Any, key: Any) -> tuple[bool, Any]:
    if isinstance(node, dict):
        if key in node:
            return True, node[key]
        if isinstance(key, str) and key.isascii() and key.isdigit() and int(key) in node:
            return True, node[int(key)]
        return False, None
    if isinstance(node, list) and isinstance(key, int) and 0 <= key < len(node):
        return True, node[key]
    return False, None


def _depth(data: Any, loc: tuple) -> int:
    """How many leading keys of `loc` exist in `data`."""
    node, n = data, 0
    for key in loc:
        found, node = _step(node, key)
        if not found:
            break
        n += 1
    return n


def _data_loc(data: Any, loc, kind: str = "") -> tuple:
    """pydantic's `loc` as a key path of `data`: the union members' tags it inserts
    (``'LambdaTarget'``, ``'float'``, ``'line'``, ...) are dropped; the last key is kept when it is
    missing or unknown (error `kind` ``missing`` / ``extra_forbidden``)."""
    loc = tuple(loc)
    out: list = []
    node = data
    for k, key in enumerate(loc):
        found, child = _step(node, key)
        if found:
            out.append(key)
            node = child
        elif k == len(loc) - 1 and kind in ("missing", "extra_forbidden"):
            out.append(key)
    return tuple(out)


# ---------------------------------------------------------------- motion and joint-control tasks
MASTER_DT = 1e-3  # the master period of the joint-control tasks [s]: the PID runs rate·MASTER_DT steps in it
FIG37_Q0 = (0.3, -0.5, 0.2, -1.0, 0.1, -0.6, 0.2)
FIG37_OFFSETS = ((0, 0, 0), (0, 0.15, 0.1), (0.1, 0.25, 0), (0.15, 0.0, -0.1), (0, 0, 0))
Force = Annotated[Finite, Ge(-1e4), Le(1e4)]  # [N]
Stiffness = Annotated[Finite, Gt(0), Le(1e8)]  # [N/m]


def _whole_master_steps(rate: float) -> float:
    sub = rate * MASTER_DT
    if abs(sub - round(sub)) > 1e-9 or round(sub) < 1:
        raise ValueError(f"rate must be a whole number of kHz (rate·{MASTER_DT:g} s = {sub:g} PID steps "
                         "per master period)")
    return rate


class IKTask(_Strict):
    """IK from random starts to FK targets of random configurations (section 3.5.2)."""

    robot: str = "modman6"
    solves: Annotated[StrictInt, Gt(0), Le(MAX_COUNT)] = 50
    seed: Annotated[StrictInt, Ge(0), Le(2**32 - 1)] = 0


class CartesianTask(_Strict):
    """Fig. 3.7: constant-orientation B-spline path through waypoints relative to the tool at q0."""

    robot: str = "modman7"
    q0: list[AngleRad] = Field(default_factory=lambda: list(FIG37_Q0))
    offsets: list[Position3] = Field(
        default_factory=lambda: [(float(x), float(y), float(z)) for x, y, z in FIG37_OFFSETS], min_length=2)
    orientation: Literal["constant"] = "constant"
    v_max: PositiveSpeed = 0.25
    a_max: Annotated[Finite, Gt(0), Le(1e3)] = 1.0
    method: Literal["ik", "resolved_rate"] = "ik"
    dt: TimeStep = 1e-3
    gain: PositiveGain = 50.0  # resolved_rate only


class TrackingTask(_Strict):
    """Joint PID tracking of a trapezoidal trajectory in PyBullet (section 2.3.1)."""

    robot: str = "modman6"
    waypoints: Optional[list[list[AngleRad]]] = Field(default=None, min_length=2)  # None: 0 -> a fixed pose
    velocity_scale: Annotated[Finite, Gt(0), Le(1.0)] = 0.5  # of the joint velocity limits
    acceleration_scale: Annotated[Finite, Gt(0), Le(10.0)] = 0.2  # of the default acceleration limits
    rate: Annotated[Finite, Gt(0), Le(1e6)] = 12000.0  # PID rate [Hz]
    feedforward: Literal["none", "gravity", "inverse_dynamics"] = "none"
    rotor_emulation: StrictBool = True
    bandwidth: Optional[Annotated[Finite, Gt(0), Le(1e5)]] = None  # [rad/s]; None: 2π·10 Hz
    tail: Annotated[Finite, Ge(0), Le(MAX_DURATION)] = 0.3  # tracked time after the trajectory ends [s]

    @field_validator("rate")
    @classmethod
    def _rate(cls, rate):
        return _whole_master_steps(rate)


class AdmittanceTask(_Strict):
    """A constant force on the tool in PyBullet; the tool moves compliantly to K⁻¹f."""

    robot: str = "modman6"
    q0: list[AngleRad] = Field(default_factory=lambda: list(FIG37_Q0[:6]))
    force: tuple[Force, Force, Force] = (10.0, -5.0, 8.0)  # [N], world frame
    mass: Union[PositiveMass, tuple[PositiveMass, PositiveMass, PositiveMass]] = 2.0  # [kg]
    stiffness: Union[Stiffness, tuple[Stiffness, Stiffness, Stiffness]] = 500.0  # [N/m]
    damping_ratio: Annotated[Finite, Ge(0), Le(100.0)] = 1.0
    duration: Duration = 1.5  # [s]
    rate: Annotated[Finite, Gt(0), Le(1e6)] = 4000.0  # PID rate [Hz]

    @field_validator("rate")
    @classmethod
    def _rate(cls, rate):
        return _whole_master_steps(rate)


class _TaskExperiment(_Strict):
    name: str
    description: str = ""
    thesis: str = ""
    label: Optional[str] = None  # the run's label in metrics.json and its directory (default: the kind)
    kind: str  # each task experiment narrows it to its Literal

    @property
    def run_label(self) -> str:
        return self.label or self.kind


class IKExperiment(_TaskExperiment):
    """A ``kind: ik`` experiment: IK from random starts (:class:`IKTask`)."""

    kind: Literal["ik"]
    params: IKTask = Field(default_factory=IKTask)


class CartesianExperiment(_TaskExperiment):
    """A ``kind: cartesian`` experiment: following the B-spline path of Fig. 3.7 (:class:`CartesianTask`)."""

    kind: Literal["cartesian"]
    params: CartesianTask = Field(default_factory=CartesianTask)


class TrackingExperiment(_TaskExperiment):
    """A ``kind: tracking`` experiment: PID tracking of a trapezoidal trajectory (:class:`TrackingTask`)."""

    kind: Literal["tracking"]
    params: TrackingTask = Field(default_factory=TrackingTask)


class AdmittanceExperiment(_TaskExperiment):
    """A ``kind: admittance`` experiment: admittance control of a push (:class:`AdmittanceTask`)."""

    kind: Literal["admittance"]
    params: AdmittanceTask = Field(default_factory=AdmittanceTask)


TaskExperiment = Union[IKExperiment, CartesianExperiment, TrackingExperiment, AdmittanceExperiment]
AnyExperiment = Union[ExperimentSpec, TaskExperiment]
KINDS = {"safety": ExperimentSpec, "ik": IKExperiment, "cartesian": CartesianExperiment,
         "tracking": TrackingExperiment, "admittance": AdmittanceExperiment}
TASK_KINDS = tuple(k for k in KINDS if k != "safety")


def _kind_of(value: Any) -> Any:
    if isinstance(value, dict):
        return value.get("kind", "safety")
    return getattr(value, "kind", None)


# built at run time from KINDS: a value for pydantic, not a static type (hence Any)
ExperimentFile: Any = Annotated[Union[tuple(Annotated[cls, Tag(kind)] for kind, cls in KINDS.items())],
                           Discriminator(_kind_of)]
_EXPERIMENT_FILE: TypeAdapter[Any] = TypeAdapter(ExperimentFile)


# ---------------------------------------------------------------- loading
_INDEX = re.compile(r"^[0-9]+$")


def _parse_overrides(overrides: list[str] | dict | None) -> list[tuple[tuple[str, ...], Any, str]]:
    """``(key path, value, how the user wrote it)`` of each override, in order."""
    if isinstance(overrides, dict):
        return [(tuple(str(k).strip().split(".")), v, f"override {k}={v!r}") for k, v in overrides.items()]
    items = []
    for item in overrides or []:
        if not isinstance(item, str) or "=" not in item:
            raise ExperimentConfigError(f"--set {item!r}: expected key=value")
        key, raw = item.split("=", 1)
        if not key.strip():
            raise ExperimentConfigError(f"--set {item}: empty key (expected key=value, e.g. duration=2)")
        try:
            value = load_yaml_text(raw, "<value>")
        except YamlSyntaxError as exc:
            raise ExperimentConfigError(f"--set {item}: the value is not valid YAML "
                                        f"({str(exc).split('invalid YAML: ', 1)[-1]})") from None
        items.append((tuple(key.strip().split(".")), value, f"--set {item}"))
    return items


def _set(data: dict, parts: tuple[str, ...], value: Any, label: str) -> None:
    node: Any = data
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        here = ".".join(parts[:k]) or "<root>"
        if isinstance(node, list):
            if not _INDEX.fullmatch(part) or int(part) >= len(node):
                raise ExperimentConfigError(f"{label}: '{part}' is not an index of '{here}' (length {len(node)}: "
                                            f"0..{len(node) - 1})")
            idx = int(part)
            if last:
                node[idx] = value
            else:
                node = node[idx]
        elif isinstance(node, dict):
            if part == "":
                raise ExperimentConfigError(f"{label}: empty key in '{'.'.join(parts)}'")
            if last:
                node[part] = value
            else:
                if node.get(part) is None:
                    node[part] = {}
                node = node[part]
        else:
            raise ExperimentConfigError(f"{label}: '{here}' is {type(node).__name__} {node!r}, not a mapping "
                                        f"or a list: it has no key '{part}'")


def apply_overrides(data: dict, overrides: list[str] | dict | None) -> dict:
    """Set dotted keys in ``data`` (list indices as numbers: controllers.1.k_p=2).

    ``overrides``: ``["key.sub=value", ...]`` (each value parsed as YAML, as ``--set``) or a
    mapping ``{"key.sub": value}`` (values used as given; a mapping value replaces the subtree).
    A key into a number or a string (``robot.x=1``), an index out of range and a value that is
    not YAML raise :class:`ExperimentConfigError` naming the override.
    """
    for parts, value, label in _parse_overrides(overrides):
        _set(data, parts, value, label)
    return data


def _legacy_task_key(data: dict) -> dict:
    """``task: ik`` (older task files) means ``kind: ik``; the key order is kept."""
    return {("kind" if k == "task" else k): v for k, v in data.items()}


def _field(loc: tuple) -> str:
    return f"field '{format_loc(loc)}'"


def _blame_overrides(where: Callable[[tuple], str], overrides: list[tuple[tuple[str, ...], Any, str]]):
    """``where`` that names the override (``--set duration=abc: field 'duration'``) for a key an
    override set (or one below or above it), and the file's line for every other key."""
    def located(loc: tuple) -> str:
        key = tuple(str(p) for p in loc)
        for parts, _, label in reversed(overrides):
            n = min(len(parts), len(key))
            if n and parts[:n] == key[:n]:
                return f"{label}: {_field(loc)}"
        return where(loc)

    return located


def validate_experiment(data: dict, where: Callable[[tuple], str] = _field,
                        check_robot: bool = True) -> AnyExperiment:
    """The experiment model of ``data`` (by its ``kind``); errors are located with ``where(loc)``.

    With `check_robot`, the robot is assembled and the joint counts, control points' links and
    frames and q0 are checked against it (before any simulation)."""
    if not isinstance(data, dict):
        raise ExperimentConfigError(f"{where(())}: an experiment must be a mapping (value: {type(data).__name__})")
    bad = non_finite(data)
    if bad is not None:  # every number of an experiment is finite, typed or not
        raise ExperimentConfigError(f"{where(bad)}: Input should be a finite number (value: "
                                    f"{_at(data, bad)!r})")
    try:
        spec = _EXPERIMENT_FILE.validate_python(data)
    except ValidationError as exc:
        err = _best_error(exc)
        loc = tuple(err["loc"])
        if err["type"] == "union_tag_invalid":
            raise ExperimentConfigError(f"{where(('kind',))}: unknown kind; known: {list(KINDS)} "
                                        f"(value: {data.get('kind')!r})") from None
        if loc and loc[0] == _kind_of(data):  # the union's tag leads the location
            loc = loc[1:]
        loc = _data_loc(data, loc, err["type"])
        raise ExperimentConfigError(f"{where(loc)}: {err['msg']} (value: {err.get('input')!r})") from None
    if isinstance(spec, ExperimentSpec):
        spec.controller_specs(where)  # validate every controller now, with its index
    if check_robot:
        _check_against_robot(spec, where)
    return spec


def _at(data: Any, loc: tuple) -> Any:
    for key in loc:
        data = data[key]
    return data


def _check_against_robot(spec: AnyExperiment, where: Callable[[tuple], str]) -> None:
    """Assemble the robot and check what depends on it: joint counts, links, frames, q0."""
    import numpy as np

    from modules import assemble

    robot_key = ("robot",) if isinstance(spec, ExperimentSpec) else ("params", "robot")
    name = spec.robot if isinstance(spec, ExperimentSpec) else getattr(spec.params, "robot", None)
    if name is None:
        return
    try:
        robot = assemble(name)
    except InvarianceError as exc:
        raise ExperimentConfigError(f"{where(robot_key)}: {exc}") from None
    dof = robot.dof

    def count(loc: tuple, values, what: str) -> None:
        if values is not None and len(values) != dof:
            raise ExperimentConfigError(f"{where(loc)}: {what}: robot {robot.name or name!r} has {dof} joints, "
                                        f"got {len(values)} values (value: {list(values)!r})")

    if isinstance(spec, ExperimentSpec):
        count(("q0",), spec.q0, "q0")
        count(("q0_deg",), spec.q0_deg, "q0_deg")
        q0 = np.asarray(spec.q0, float) if spec.q0 is not None else (
            np.radians(spec.q0_deg) if spec.q0_deg is not None else np.zeros(dof))
        outside = np.flatnonzero((q0 < robot.lower_limits - 1e-12) | (q0 > robot.upper_limits + 1e-12))
        if outside.size:
            j = int(outside[0])
            key = ("q0_deg", j) if spec.q0_deg is not None else ("q0", j)
            raise ExperimentConfigError(
                f"{where(key)}: q0 of joint {j + 1} is outside its limits [{np.degrees(robot.lower_limits[j]):g}, "
                f"{np.degrees(robot.upper_limits[j]):g}] deg (value: {np.degrees(q0[j]):g} deg)")
        frames = set(robot.frames) | {"universe"} | {f"link{i}" for i in range(1, dof + 1)}
        for k, cp in enumerate(spec.control_points):
            if cp.link is not None and not 1 <= cp.link <= dof:
                raise ExperimentConfigError(f"{where(('control_points', k, 'link'))}: control point {cp.name!r}: "
                                            f"robot {robot.name or name!r} has links 1..{dof} (moved by joints "
                                            f"1..{dof}) (value: {cp.link})")
            if cp.frame is not None and cp.frame not in frames:
                raise ExperimentConfigError(f"{where(('control_points', k, 'frame'))}: control point {cp.name!r}: "
                                            f"no frame {cp.frame!r} in robot {robot.name or name!r}; frames: "
                                            f"{sorted(frames)}")
        for i, c in enumerate(spec.controller_specs(where)):
            if isinstance(c.nominal.goal, list):
                count(("controllers", i, "nominal", "goal"), c.nominal.goal, f"controller {c.label!r}: nominal goal")
    else:
        params = spec.params
        count(("params", "q0"), getattr(params, "q0", None), "q0")
        for k, row in enumerate(getattr(params, "waypoints", None) or []):
            count(("params", "waypoints", k), row, "waypoint")


def load_experiment(path: str | Path, overrides: list[str] | dict | None = None) -> tuple[AnyExperiment, dict]:
    """Validated experiment (its class by ``kind``) and the resolved plain data (after overrides)."""
    path = Path(path)
    if not path.is_file():
        raise ExperimentConfigError(f"{path}: no such experiment file")
    doc = LocatedYaml.from_file(path)
    if not isinstance(doc.data, dict):
        raise ExperimentConfigError(f"{path}: an experiment file must be a mapping")
    parsed = _parse_overrides(overrides)
    data = doc.data
    for parts, value, label in parsed:
        _set(data, parts, value, label)
    where = _blame_overrides(doc.where, parsed)
    if "task" in data and "kind" not in data:  # errors name the key as written
        located = where
        where = lambda loc: located(("task",) + loc[1:] if loc[:1] == ("kind",) else loc)  # noqa: E731
        data = _legacy_task_key(data)
    return validate_experiment(data, where), data
