"""The one interface every controller implements, and the one argument order of nominal inputs.

A controller is any object with

    command: Command                                   what step() returns (joint velocities,
                                                       accelerations or torques)
    step(q, dq, objects, t) -> (command, info)         one control step

with q, dq the measured joint positions and velocities (n,), ``objects`` the states of the
objects the robot must keep away from (a sequence of :class:`~invariance.objects.ObjectState`,
possibly empty) and t the time [s]. ``info`` is a :class:`StepInfo`: typed fields of the
controller's own, and ``record()`` giving the flat name -> number (or per-point array) mapping
a recorder writes as time-series columns. The hierarchical controller (section 4.4), the
invariance controller (chapter 5), the manipulability controller (section 4.5.1) and the
baselines implement it; so can a user's own controller::

    class Hold:
        command = Command.VELOCITY
        def step(self, q, dq, objects, t):
            return np.zeros_like(q), SimpleInfo({})

A nominal input (the task the controller modifies as little as needed) is a callable
``nominal(q, dq, t) -> u`` (:class:`Nominal`), in that order everywhere.

The input contract of ``step``, checked once at its boundary by the project's controllers:

* q, dq must have shape (n,) exactly: anything else (a scalar, n ± 1 entries, (n, 1)) is a
  programming error and raises :class:`~invariance.errors.InputShapeError` naming the argument
  and the expected shape (:func:`check_joint_state`; never broadcast);
* objects are :class:`~invariance.objects.ObjectState` (shape-checked when they are built);
* a non-finite measurement (NaN or ±inf in q, dq, or an object's position, velocity or
  acceleration; :func:`nonfinite_inputs`) is not an error: the controller returns its documented
  safe command (hold or brake) and says so in its info (a :class:`Fault` code, flags or mode);
* an object at a control point (distance ≤ :data:`CONTACT_DISTANCE`) is the most dangerous
  situation, answered by the controller's emergency response, never by the nominal input.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum, IntEnum
from typing import Mapping, Protocol, Sequence, Union, runtime_checkable

import numpy as np

from invariance.errors import InputShapeError
from invariance.finite import all_finite
from invariance.objects import ObjectState

Signal = Union[float, np.ndarray]  # a number, or one per control point
Column = Union[Signal, str, list]  # what a recorder writes: numbers, text, lists (joined)

CONTACT_DISTANCE = 1e-9  # [m] an object this close to a control point is at it (its direction is lost)


class Command(str, Enum):
    """The kind of joint command a controller returns."""

    VELOCITY = "velocity"
    ACCELERATION = "acceleration"
    TORQUE = "torque"


@runtime_checkable
class StepInfo(Protocol):
    """What a step did: the controller's typed fields, and :meth:`record` for a recorder."""

    def record(self) -> Mapping[str, Column]:
        """Columns of this step: name -> float, or an array with one value per control point."""
        ...


@dataclass(frozen=True)
class SimpleInfo:
    """A :class:`StepInfo` that is just its columns (for simple or user-written controllers)."""

    columns: Mapping[str, Column] = field(default_factory=dict)

    def record(self) -> Mapping[str, Column]:
        """The columns as given."""
        return self.columns


@runtime_checkable
class Controller(Protocol):
    """``step(q, dq, objects, t) -> (command, info)``; ``command`` says what is returned."""

    command: Command

    def step(self, q: np.ndarray, dq: np.ndarray, objects: Sequence[ObjectState],
             t: float) -> tuple[np.ndarray, StepInfo]:
        """One control step: (the command of kind ``command``, a :class:`StepInfo` of what the step did)."""
        ...


class Nominal(Protocol):
    """The nominal input u_nom(q, q̇, t) a controller modifies (velocity, acceleration or torque)."""

    def __call__(self, q: np.ndarray, dq: np.ndarray, t: float) -> np.ndarray:
        """The nominal input u_nom(q, q̇, t)."""
        ...


class Fault(IntEnum):
    """What kept a step from its normal computation (the number is the recorded ``fault`` column)."""

    NONE = 0
    NONFINITE_INPUT = 1  # NaN/inf in q, dq or an object state: the safe command
    OBJECT_AT_POINT = 2  # an object at a control point: the emergency response
    NONFINITE_OUTPUT = 3  # finite inputs gave a non-finite command: the safe command


def check_joint_state(q, dq, n: int, where: str) -> tuple[np.ndarray, np.ndarray]:
    """q, dq as float arrays of shape (n,); any other shape raises
    :class:`~invariance.errors.InputShapeError` naming the argument (never broadcast)."""
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    if q.shape != (n,):
        raise InputShapeError("q", f"({n},)", q.shape, where)
    if dq.shape != (n,):
        raise InputShapeError("dq", f"({n},)", dq.shape, where)
    return q, dq


def nonfinite_inputs(q: np.ndarray, dq: np.ndarray, objects: Sequence[ObjectState] | None) -> tuple[str, ...]:
    """The flags of the non-finite measurements of a step: ``nonfinite_q``, ``nonfinite_dq``,
    ``nonfinite_object`` (any of an object's position, velocity, acceleration); () if all are finite.

    One sum per step decides the common case (NaN and ±inf propagate through it, inf - inf is
    NaN); only if it is not finite (or overflows) are the entries checked one array at a time."""
    arrays = [q, dq]
    for o in objects or ():
        arrays += (o.position, o.velocity, o.acceleration)
    if all_finite(*arrays):  # the common case: one call for every array
        return ()
    out: tuple[str, ...] = ()
    if not np.isfinite(q).all():
        out += ("nonfinite_q",)
    if not np.isfinite(dq).all():
        out += ("nonfinite_dq",)
    for o in objects or ():
        if not (np.isfinite(o.position).all() and np.isfinite(o.velocity).all() and np.isfinite(o.acceleration).all()):
            out += ("nonfinite_object",)
            break
    return out
