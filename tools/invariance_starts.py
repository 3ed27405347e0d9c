"""Random safe starts for the chapter-5 invariance controller: does the 1 kHz loop stay in the set?

    python tools/invariance_starts.py                   # 100 starts, indy7_invariance_safe settings
    python tools/invariance_starts.py -n 1000 --seed 7 --experiment indy7_invariance_safe
    python tools/invariance_starts.py -n 100 --no-preparatory   # the same starts, repulsive row only
    python tools/invariance_starts.py --show 17          # one start, step by step (modes, y_r, y_p)
    python tools/invariance_starts.py --no-joint-limits  # the controller without the robot's joint limits

Each start k (rng = numpy.random.default_rng([seed, k])): q0 uniform within the joint limits
(shrunk by 5 %), q̇0 = 0; a point object at distance d0 from the experiment's first control point,
from a uniformly random direction e, flying at speed v ∈ [0.1, 1] m/s straight at the point's
initial position (arrival time d0/v ∈ [0.3, 1.5] s), redrawn until the start is safe: every
repulsive row has y = h - threshold < 0. The controller is the experiment's invariance
controller entry (the one with the preparatory constraint unless ``--no-preparatory``) with the
runner's default look-ahead rows (invariance.constraints.lookahead, the path 0.5 s ahead; ``--copies point``:
point copies; ``--lookahead none``: the
thesis's rows, as the experiment file itself runs them), nominal
PD back to q0, given the robot's joint limits (positions and speeds, as the experiment runner gives
them: the joint limits' box of :mod:`invariance.control.joint_box`; ``--no-joint-limits``: without
them, the arm free to spin up past its speed limits, as this tool ran before 2026-12-22), and the loop
is the kinematic double integrator of ``sim.world``'s acceleration mode, integrated exactly over each
step with the command held (zero-order hold):

    q+ = q + q̇ dt + U dt²/2,   q̇+ = q̇ + U dt,   U clipped to the experiment's acceleration bounds.

No PyBullet: the numbers are the controller's own y = h - threshold at every sample. Reported per
start: the largest y of the repulsive rows (``excess_r``) and of the preparatory rows while they
are considered (``excess_p``), the largest rise of y_p over one step of the dangerous-initial-state
mode (``prep_rise``), the number of mode changes (``switches``) and of relaxed QPs. A start
*leaves the set* when excess_r > tol (1e-3); it is *bound-limited* when at some step a row that
was out could not be held by any input within the acceleration bounds (the controller's flag
``rate_capped_by_bounds``: ẏ_min > -y/dt): from such a start {h ≤ threshold} is not reachable
again at once, whatever the rule (whether some input sequence over the whole run could have kept it
inside is what ``tools/escape_oracle.py`` asks). Exit status 1 if any start leaves the set.
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from invariance.constraints.design import ConstraintKind
from invariance.constraints.lookahead import DEFAULT_LOOKAHEAD
from invariance.control.invariance_config import controller_from_config
from invariance.control.invariance_control import InvarianceController, Mode
from invariance.control.joint_box import JointLimits
from invariance.control.nominal import PDNominal
from invariance.objects import ObjectState

CART, PREP = int(ConstraintKind.CARTESIAN), int(ConstraintKind.PREPARATORY)


@dataclass
class StartResult:
    """What one start did (module docstring)."""

    k: int
    speed: float
    distance: float
    excess_r: float
    excess_p: float
    prep_rise: float
    switches: int
    relaxed: int
    modes: dict = field(default_factory=dict)
    first_violation: int = -1
    capped: int = 0  # steps on which some out-of-set row could not be held within the bounds

    @property
    def bound_limited(self) -> bool:
        """True when the bounds alone made a row rise (no admissible input held it) at some step."""
        return self.capped > 0

    def left(self, tol: float = 1e-3) -> bool:
        """True when a repulsive row went more than ``tol`` above its threshold."""
        return self.excess_r > tol


class Harness:
    """The controller of one experiment, rebuilt per start around one compiled constraint set."""

    def __init__(self, experiment: str = "indy7_invariance_safe", preparatory: bool = True, dt: float = 1e-3,
                 duration: float = 2.0, settings: dict | None = None, joint_limits: bool = True,
                 lookahead: list | None = None, swept: bool | None = None):
        from sim.experiment import Experiment
        from sim.runner import _invariance_config

        exp = Experiment.load(experiment)
        spec = exp.spec
        entry = next(c for c in spec.controller_specs() if c.type == "invariance"
                     and bool(c.invariance.get("controller", {}).get("use_preparatory", True)) == preparatory)
        from modules import assemble

        self.robot = assemble(spec.robot)
        self.model = self.robot.to_pinocchio()
        self.n = self.model.nv
        cfg = _invariance_config(entry, spec, np.zeros(self.n))
        if settings:
            cfg["controller"] = {**cfg.get("controller", {}), **settings}
        # the look-ahead times (invariance.constraints.lookahead): the default of the runner for every file that
        # does not name its own (the thesis's experiments name none, lookahead: []); []: none
        cfg["lookahead"] = list(DEFAULT_LOOKAHEAD if lookahead is None else lookahead)
        if swept is not None:  # the copies' kind (point or swept path); None: the default, DEFAULT_SWEPT
            cfg["swept"] = bool(swept)
        ctl = controller_from_config(self.model, cfg)
        self.ev, self.settings = ctl.ev, ctl.s
        self.nom = dict(cfg["nominal"])
        self.lb, self.ub = ctl.lb, ctl.ub
        self.lo, self.hi = np.asarray(self.robot.lower_limits, float), np.asarray(self.robot.upper_limits, float)
        self.dt, self.steps = dt, int(round(duration / dt))
        self.point = 0
        # the robot's joint limits, given to the controller as the experiment runner gives them (sim.runner)
        self.limits = JointLimits(self.robot.lower_limits, self.robot.upper_limits,
                                  self.robot.velocity_limits) if joint_limits else None

    def controller(self, q0) -> InvarianceController:
        """A fresh controller (its solver and mode state) with the PD nominal back to q0."""
        nom = PDNominal(np.asarray(q0, float), kp=self.nom.get("kp", 25.0), kd=self.nom.get("kd", 10.0))
        return InvarianceController(self.ev, nom, self.settings, limits=self.limits)

    def scenario(self, seed: int, k: int):
        """(q0, object position, object velocity, speed, distance) of start k, safe at t = 0."""
        rng = np.random.default_rng([seed, k])
        mid, half = (self.lo + self.hi) / 2, 0.95 * (self.hi - self.lo) / 2
        dq0 = np.zeros(self.n)
        for _ in range(1000):
            q0 = mid + half * rng.uniform(-1, 1, self.n)
            e = rng.normal(size=3)
            e /= np.linalg.norm(e)
            v = rng.uniform(0.1, 1.0)
            d0 = v * rng.uniform(0.3, 1.5)
            x_tool = self.ev.motion.evaluate(q0, dq0).positions[self.point]
            xo, vo = x_tool + d0 * e, -v * e
            vals = self.ev.evaluate(q0, dq0, [ObjectState(xo, vo)])
            if np.all(vals.y[(vals.kind == CART) & self.ev.real] < 0):  # the object's rows (not its look-ahead)
                return q0, xo, vo, v, d0
        raise RuntimeError(f"start {k}: no safe start in 1000 draws")

    def run(self, seed: int, k: int, trace: bool = False):
        """Simulate start k: a :class:`StartResult` (and the per-step trace if ``trace``)."""
        q0, xo0, vo, v, d0 = self.scenario(seed, k)
        ctl = self.controller(q0)
        q, dq = q0.copy(), np.zeros(self.n)
        dt = self.dt
        ex_r = ex_p = rise = -np.inf
        switches = relaxed = capped = 0
        first = -1
        modes: dict[str, int] = {}
        last_mode, last_yp = None, None
        rows = []
        for i in range(self.steps):
            t = i * dt
            obj = ObjectState(xo0 + vo * t, vo)
            u, info = ctl.step(q, dq, [obj], t)
            y, kind, real = info.y, info.kind, self.ev.real  # real: the object's rows, not its look-ahead copies
            yr = float(np.max(y[(kind == CART) & real]))
            prep = (kind == PREP) & real
            yp = float(np.max(y[prep])) if prep.any() else np.nan
            if yr > ex_r:
                ex_r = yr
            if first < 0 and yr > 1e-3:
                first = i
            if info.prep_row >= 0 or (prep.any() and np.isin(np.flatnonzero(prep), info.active).any()):
                ex_p = max(ex_p, yp)
            if info.mode == Mode.DANGEROUS_INITIAL and last_yp is not None and last_mode == Mode.DANGEROUS_INITIAL:
                rise = max(rise, yp - last_yp)
            if last_mode is not None and info.mode != last_mode:
                switches += 1
            relaxed += info.status.value == "relaxed"
            capped += "rate_capped_by_bounds" in info.flags
            modes[info.mode.value] = modes.get(info.mode.value, 0) + 1
            if trace:
                rows.append((i, info.mode.value, yr, yp, info.label, ",".join(info.flags)))
            last_mode, last_yp = info.mode, yp
            u = np.minimum(np.maximum(u, self.lb), self.ub)
            q, dq = q + dq * dt + 0.5 * u * dt * dt, dq + u * dt
        res = StartResult(k, float(v), float(d0), float(ex_r), float(ex_p) if np.isfinite(ex_p) else np.nan,
                          float(rise) if np.isfinite(rise) else 0.0, switches, relaxed, modes, first, capped)
        return (res, rows) if trace else res


def run_starts(n: int = 100, seed: int = 0, experiment: str = "indy7_invariance_safe", preparatory: bool = True,
               duration: float = 2.0, settings: dict | None = None, progress: bool = False,
               joint_limits: bool = True, lookahead: list | None = None, swept: bool | None = None,
               workers: int = 1) -> list[StartResult]:
    """Starts 0..n-1 of ``seed`` (module docstring), in ``workers`` processes (one harness each)."""
    args = dict(experiment=experiment, preparatory=preparatory, duration=duration, settings=settings,
                joint_limits=joint_limits, lookahead=lookahead, swept=swept)
    out = []
    t0 = time.perf_counter()
    if workers > 1:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(workers, initializer=_init_worker, initargs=(args,)) as pool:
            it = pool.imap(_run_one, [(seed, k) for k in range(n)], chunksize=4)
            for k, r in enumerate(it):
                out.append(r)
                _progress(progress, k, n, t0)
        return out
    h = Harness(**args)
    for k in range(n):
        out.append(h.run(seed, k))
        _progress(progress, k, n, t0)
    return out


def _progress(progress: bool, k: int, n: int, t0: float) -> None:
    if progress and (k + 1) % max(1, n // 20) == 0:
        el = time.perf_counter() - t0
        print(f"  {k + 1}/{n} starts, {el:.0f} s, ETA {el / (k + 1) * (n - k - 1):.0f} s", file=sys.stderr, flush=True)


_HARNESS: Harness | None = None


def _init_worker(args: dict) -> None:
    global _HARNESS
    _HARNESS = Harness(**args)


def _run_one(job: tuple[int, int]) -> StartResult:
    assert _HARNESS is not None
    return _HARNESS.run(*job)


def summary(results: list[StartResult], tol: float = 1e-3) -> dict:
    """Counts over the starts: how many left the set, the largest excesses, rises and switches."""
    ex = np.array([r.excess_r for r in results])
    ep = np.array([r.excess_p for r in results])
    sw = np.array([r.switches for r in results])
    return {"starts": len(results), "left": int(np.sum(ex > tol)), "max_excess_r": float(ex.max()),
            "max_excess_p": float(np.nanmax(ep)) if np.isfinite(ep).any() else float("nan"),
            "max_prep_rise": float(max(r.prep_rise for r in results)),
            "switches_max": int(sw.max()), "switches_mean": float(sw.mean()),
            "relaxed_runs": int(sum(r.relaxed > 0 for r in results)),
            "left_bound_limited": int(sum(r.left(tol) and r.bound_limited for r in results)),
            "dangerous_runs": int(sum(r.modes.get("dangerous_initial", 0) > 0 for r in results)),
            "worst": [k for k in np.argsort(-ex)[:5].tolist()]}


def main(argv=None) -> int:
    """Command line (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--experiment", default="indy7_invariance_safe")
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--no-preparatory", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a controller setting, e.g. --set socp_keep_repulsive=false")
    ap.add_argument("--show", type=int, default=None, help="trace one start")
    ap.add_argument("--tol", type=float, default=1e-3)
    ap.add_argument("--lookahead", default=None, metavar="T1,T2,...",
                    help="the look-ahead times [s] (invariance.constraints.lookahead); 'none': without (the thesis's "
                         "rows, as the experiment files run them); default: the runner's default, 0.5")
    ap.add_argument("--copies", choices=("swept", "point"), default=None,
                    help="the look-ahead copies: the object's path up to each time (swept) or its end point; "
                         "default: the runner's default")
    ap.add_argument("--workers", type=int, default=1, help="processes (one harness each)")
    ap.add_argument("--no-joint-limits", action="store_true",
                    help="the controller without the robot's joint limits (the runner gives them)")
    a = ap.parse_args(argv)
    swept = None if a.copies is None else a.copies == "swept"
    import yaml

    settings = {k: yaml.safe_load(v) for k, v in (s.split("=", 1) for s in a.set)}
    look = None if a.lookahead is None else [] if a.lookahead == "none" else [float(t) for t in a.lookahead.split(",")]
    if a.show is not None:
        h = Harness(a.experiment, not a.no_preparatory, duration=a.duration, settings=settings,
                    joint_limits=not a.no_joint_limits, lookahead=look, swept=swept)
        res, rows = h.run(a.seed, a.show, trace=True)
        last = None
        for i, mode, yr, yp, label, flags in rows:
            if mode != last or yr > -0.02 or (yp == yp and yp > -0.02):
                print(f"{i:5d} {mode:18s} y_r={yr:+.5f} y_p={yp:+.5f} {label} {flags}")
            last = mode
        print(asdict(res))
        return 0
    t0 = time.perf_counter()
    res = run_starts(a.n, a.seed, a.experiment, not a.no_preparatory, a.duration, settings, progress=True,
                     joint_limits=not a.no_joint_limits, lookahead=look, swept=swept, workers=a.workers)
    el = time.perf_counter() - t0
    s = summary(res, a.tol)
    for r in res:
        if r.left(a.tol):
            print(f"start {r.k}: excess_r={r.excess_r:.4f} excess_p={r.excess_p:.4f} rise={r.prep_rise:.4f} "
                  f"switches={r.switches} relaxed={r.relaxed} capped={r.capped} first={r.first_violation} {r.modes}")
    print({**s, "seconds": round(el, 1)})
    return 1 if s["left"] else 0


if __name__ == "__main__":
    sys.exit(main())
