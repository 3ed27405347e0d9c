"""The control loop: objects, measurement, controller, recorder, world step, at a fixed dt.

One iteration at time t (t = 0, dt, 2 dt, ... while t < duration):

1. every object is moved to its scripted state at t (:meth:`World.place_objects`);
2. the world is measured (joint state, control points, distances, contact);
3. the controller's step is called, ``command, info = controller.step(q, dq, objects, t)``
   (:class:`invariance.control.protocol.Controller`), with ``objects`` the objects'
   :class:`~invariance.objects.ObjectState` (position, velocity, acceleration, size: what the
   controller may know): the truth, or with a ``sensor`` (:class:`sim.sensing.ObjectSensor`) what
   it has delivered by t; its wall time is measured with ``time.perf_counter`` around this call
   only;
4. the row (t, q, dq, command, distances, contacts, control points, true object positions, control
   time, ``info.record()``, optionally renamed by ``columns``; with a sensor the positions it gave,
   with an actuator the tracking error ‖q_r - q‖∞) is recorded;
5. the world applies the command for dt (:meth:`World.step`).

So row k holds the state at t_k and the command applied on [t_k, t_k + dt).
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from invariance.control.protocol import Controller

from .measurements import Measurer
from .objects import SimObject
from .recorder import Recorder
from .sensing import ObjectSensor
from .world import SimError, World

log = logging.getLogger(__name__)

Columns = Callable[[Mapping[str, Any]], Mapping[str, Any]]  # info.record() -> recorded columns
Progress = Callable[[int, int, float], None]  # (step, total steps, simulated time)


@dataclass(frozen=True)
class LoopResult:
    """What a run did: step count, wall times (total, controller, world), the recorder."""

    steps: int
    wall_time: float
    controller_time: float
    world_time: float
    recorder: Recorder | None

    @property
    def world_step_time(self) -> float:
        """Mean wall time per step spent outside the controller (objects, measuring, stepping)."""
        return self.world_time / self.steps if self.steps else 0.0


def run_loop(world: World, objects: Iterable[SimObject], controller: Controller, duration: float,
             recorder: Recorder | None = None, progress: Progress | None = None, *,
             measurer: Measurer | None = None, progress_every: int = 100,
             columns: Columns | None = None, sensor: ObjectSensor | None = None) -> LoopResult:
    """Run ``controller`` on ``world`` for ``duration`` seconds of simulated time.

    Objects not yet in the world are added. ``measurer`` defaults to one without control points
    (distances to all objects only). ``progress(step, total, t)`` is called every
    ``progress_every`` steps and after the last one. ``sensor``: the controller sees the objects
    through it (:mod:`sim.sensing`); the measurements and the recording keep the truth.
    """
    for obj in objects:
        if obj.name not in world.objects:
            world.add_object(obj)
        elif world.objects[obj.name] is not obj:
            raise SimError(f"another object named {obj.name!r} is already in the world")
    measurer = measurer or Measurer(world)
    if recorder is not None and recorder.dt is None:
        recorder.dt = world.dt
    total = int(np.ceil(duration / world.dt - 1e-9))
    t_ctrl = 0.0
    start = time.perf_counter()
    for k in range(total):
        t = world.time
        states = world.place_objects(t)
        m = measurer.measure()
        seen = list(states.values()) if sensor is None else sensor.observe(t, states)
        c0 = time.perf_counter()
        command, info = controller.step(m.q, m.dq, seen, t)
        ct = time.perf_counter() - c0
        t_ctrl += ct
        if recorder is not None:
            q_ref = world.q_ref
            recorder.record(t, m.q, m.dq, command,
                            distances={n: d.distance for n, d in m.distances.items()},
                            contacts={n: d.contact for n, d in m.distances.items()},
                            points=m.points, objects={n: s.position for n, s in states.items()},
                            control_time=ct, info=columns(info.record()) if columns else info.record(),
                            seen=None if sensor is None else sensor.seen_positions(),
                            tracking_error=None if q_ref is None else float(np.max(np.abs(q_ref - m.q))))
        world.step(command)
        if progress is not None and ((k + 1) % progress_every == 0 or k + 1 == total):
            progress(k + 1, total, world.time)
    wall = time.perf_counter() - start
    log.debug("run_loop: %d steps in %.3f s (controller %.3f s)", total, wall, t_ctrl)
    return LoopResult(total, wall, t_ctrl, wall - t_ctrl, recorder)
