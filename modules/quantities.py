"""Numbers of the configuration files (modules, robots, experiments) with their physical ranges.

Every numeric field of a schema is one of these pydantic types (or ``Annotated[Finite, Gt(0),
Le(...)]`` with its own bounds): a finite real (NaN and ±inf,
written ``.nan`` / ``.inf`` in YAML, are refused: "Input should be a finite number"), never a
boolean or a string (strict: ``True`` is not 1, ``"0.5"`` is not 0.5), within the range its unit
allows. The ranges are wide (they catch typos and overflows, not design choices):

==================  ==========================================  ===============================
quantity            range                                       e.g.
==================  ==========================================  ===============================
mass                [0, 1e4] kg (0 only for a massless link)    ``mass``
length / position   |x| <= 100 m                                ``xyz``, ``com``, ``offset``
size, radius        (0, 100] m                                  ``radius``, ``length``, ``size``
inertia entry       |I| <= 1e8 kg m² (1e4 kg at 100 m)          ``inertia``
angle [rad]         |q| <= 2π·10                                ``q0``, ``rpy``
angle [deg]         |q| <= 3600°                                ``q0_deg``, ``rpy_deg``
time step           [1e-5, 0.1] s                               ``dt``
duration            (0, 3600] s                                 ``duration``
speed               [0, 100] m/s                                ``speed``
gain                [0, 1e6], finite                            ``k_p``, ``gain``
joint acceleration  (0, 1e5] rad/s²                             ``acceleration_limit``
==================  ==========================================  ===============================
"""
from __future__ import annotations

import math
from typing import Annotated, Any

from annotated_types import Ge, Gt, Le
from pydantic import Field

MAX_LENGTH = 100.0  # [m] any coordinate, size or distance
MAX_MASS = 1e4  # [kg]
MAX_INERTIA = MAX_MASS * MAX_LENGTH**2  # [kg m^2]
MAX_ANGLE_RAD = 2 * math.pi * 10
MAX_ANGLE_DEG = 360.0 * 10
MIN_DT, MAX_DT = 1e-5, 0.1  # [s]
MAX_DURATION = 3600.0  # [s]
MAX_SPEED = 100.0  # [m/s]
MAX_GAIN = 1e6
MAX_TORQUE = 1e6  # [N m] or [N]
MAX_JOINT_SPEED_DEG = 36000.0  # [deg/s] (100 turns per second)
MAX_GEAR_RATIO = 1e4
MAX_STIFFNESS = 1e12  # [N m/rad]
MAX_COUNT = 10_000_000  # samples, solves
MAX_JOINT_ACCEL = 1e5  # [rad/s^2]


Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]  # a finite number, not a bool, not a str
StrictInt = Annotated[int, Field(strict=True)]  # an int, not a bool, not 2.0
Length = Annotated[Finite, Ge(-MAX_LENGTH), Le(MAX_LENGTH)]
PositiveLength = Annotated[Finite, Gt(0), Le(MAX_LENGTH)]
NonNegativeLength = Annotated[Finite, Ge(0), Le(MAX_LENGTH)]
Mass = Annotated[Finite, Ge(0), Le(MAX_MASS)]
PositiveMass = Annotated[Finite, Gt(0), Le(MAX_MASS)]
InertiaEntry = Annotated[Finite, Ge(-MAX_INERTIA), Le(MAX_INERTIA)]
AngleRad = Annotated[Finite, Ge(-MAX_ANGLE_RAD), Le(MAX_ANGLE_RAD)]
AngleDeg = Annotated[Finite, Ge(-MAX_ANGLE_DEG), Le(MAX_ANGLE_DEG)]
TimeStep = Annotated[Finite, Ge(MIN_DT), Le(MAX_DT)]
Duration = Annotated[Finite, Gt(0), Le(MAX_DURATION)]
StartTime = Annotated[Finite, Ge(0), Le(MAX_DURATION)]
Speed = Annotated[Finite, Ge(0), Le(MAX_SPEED)]
PositiveSpeed = Annotated[Finite, Gt(0), Le(MAX_SPEED)]
Gain = Annotated[Finite, Ge(0), Le(MAX_GAIN)]
PositiveGain = Annotated[Finite, Gt(0), Le(MAX_GAIN)]
Count = Annotated[StrictInt, Gt(0), Le(MAX_COUNT)]
JointAcceleration = Annotated[Finite, Gt(0), Le(MAX_JOINT_ACCEL)]  # [rad/s^2]

Vec3 = tuple[Finite, Finite, Finite]
Position3 = tuple[Length, Length, Length]
Size3 = tuple[PositiveLength, PositiveLength, PositiveLength]
RpyDeg = tuple[AngleDeg, AngleDeg, AngleDeg]
RpyRad = tuple[AngleRad, AngleRad, AngleRad]


def non_finite(value: Any, path: tuple = ()) -> tuple | None:
    """The path of the first NaN or ±inf float in plain data (nested dicts and lists), else None:
    for the untyped parts of a file that a schema passes on as they are."""
    if isinstance(value, float) and not math.isfinite(value):
        return path
    if isinstance(value, dict):
        for k, v in value.items():
            found = non_finite(v, path + (k,))
            if found is not None:
                return found
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            found = non_finite(v, path + (i,))
            if found is not None:
                return found
    return None
