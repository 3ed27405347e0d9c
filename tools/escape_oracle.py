"""Could any input have kept a random safe start in the set? A trajectory-optimization oracle.

    python tools/escape_oracle.py --seed 7 107 30 112           # these starts of tools/invariance_starts.py
    python tools/escape_oracle.py --seed 7 --leaving leaving.json  # the starts a run of that tool lost

A start of :mod:`tools.invariance_starts` *leaves the set* when the controller lets a repulsive row
rise more than 1e-3 above its threshold. Whether that is the controller's fault depends on the start:
with bounded accelerations and position and speed limits, {h ≤ threshold} is not controlled
invariant everywhere, and from some safe starts no input keeps the object out. The oracle asks the
question directly, as a nonlinear program over the whole run (CasADi + IPOPT, exact derivatives):

    find U_0..U_{N-1} (piecewise constant over Δ = ``interval``, default 10 ms)
    s.t.  q_{k+1} = q_k + Δ q̇_k + ½Δ² U_k,  q̇_{k+1} = q̇_k + Δ U_k      (the harness's exact step)
          lb ≤ U_k ≤ ub                          (the experiment's acceleration bounds)
          q⁻ ≤ q_k ≤ q⁺,  |q̇_k| ≤ v̄            (the robot's joint limits)
          y_r(q_k, q̇_k, x_obj(t_k), ẋ_obj) ≤ -δ   (every repulsive row at every knot; δ = ``margin``;
                                                   the object's rows, not its look-ahead copies)
    min Σ ‖U_k‖²,  from the start's q_0 and q̇_0 = 0.

A solution is then *verified*: the held inputs are replayed through the harness's own 1 kHz
integration and the constraint evaluator gives y_r at every millisecond; the start is **escapable**
when that replay keeps every repulsive row within 1e-3 of its threshold and every joint within its
limits. IPOPT is a local solver, so "no escape found" is not a proof that none exists: the oracle
retries from a second initial guess (the arm at rest and the arm turning its first joint away) and
reports ``not found`` otherwise. So escapable counts are exact lower bounds on the starts a perfect
controller keeps; the rest are probably, not certainly, lost for every controller.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np
from invariance_starts import CART, Harness  # tools/ is on sys.path when this runs as a script

from invariance.codegen.symbolic_kinematics import symbolic_kinematics
from invariance.constraints.design import CartesianConstraint
from invariance.objects import ObjectState


@dataclass
class EscapeResult:
    """The oracle's answer for one start (module docstring)."""

    k: int
    escapable: bool
    status: str  # IPOPT's return status of the kept attempt
    replay_excess_r: float  # the largest y_r of the 1 kHz replay (nan: no solution to replay)
    replay_limit_excess: float  # the largest excursion past a joint's position or speed limit in the replay
    seconds: float


class EscapeOracle:
    """The NLP of the module docstring for the starts of one :class:`Harness`."""

    def __init__(self, harness: Harness, interval: float = 0.01, margin: float = 0.02, max_iter: int = 400):
        self.h = harness
        self.steps_per = int(round(interval / harness.dt))
        if self.steps_per < 1 or abs(self.steps_per * harness.dt - interval) > 1e-12:
            raise ValueError(f"interval {interval} must be a multiple of the harness's dt {harness.dt}")
        self.interval, self.margin, self.max_iter = float(interval), float(margin), int(max_iter)
        self.N = harness.steps // self.steps_per
        self._y = self._repulsive_function()

    def _repulsive_function(self) -> ca.Function:
        """y_r(q, q̇, x_obj, ẋ_obj): every repulsive row of the harness's constraint set, symbolic."""
        ev = self.h.ev
        n = self.h.n
        q, dq = ca.SX.sym("q", n), ca.SX.sym("dq", n)
        if ev.cset.n_real > 1:
            raise ValueError(f"the oracle handles one object, the constraint set has {ev.cset.n_real}")
        xo, vo = ca.SX.sym("xo", 3), ca.SX.sym("vo", 3)
        Rs, ps, _, _ = symbolic_kinematics(self.h.model, q)
        cps = ev.motion.cps
        pos = [Rs[j] @ ca.DM(loc) + ps[j] for j, loc in zip(cps.parent_joint, cps.local_positions)]
        rows = []
        for e in ev.cset.entries:
            c = e.constraint
            if not isinstance(c, CartesianConstraint):
                continue
            for pt, ob, par in zip(e.points, e.objects, e.params):
                if ob >= 1:  # a look-ahead copy's row (invariance.constraints.lookahead): the object's own rows only
                    continue
                x = pos[int(pt)]
                xd = ca.jtimes(x, q, dq)
                hval = ca.substitute(c.h, ca.vertcat(c.x, c.xd, c.p_sym), ca.vertcat(x - xo, xd - vo, ca.DM(par)))
                rows.append(hval - float(par[c.param_names.index("threshold")]))
        return ca.Function("y_r", [q, dq, xo, vo], [ca.vertcat(*rows)])

    def _solve(self, q0, xo0, vo, guess):
        h, N, D = self.h, self.N, self.interval
        n = h.n
        opti = ca.Opti()
        U = opti.variable(n, N)
        Q, DQ = opti.variable(n, N + 1), opti.variable(n, N + 1)  # multiple shooting: the states are variables
        lim = h.limits
        opti.subject_to(Q[:, 0] == q0)
        opti.subject_to(DQ[:, 0] == 0)
        opti.subject_to(Q[:, 1:] == Q[:, :-1] + D * DQ[:, :-1] + 0.5 * D * D * U)
        opti.subject_to(DQ[:, 1:] == DQ[:, :-1] + D * U)
        t = D * np.arange(1, N + 1)
        XO = ca.DM(xo0[:, None] + vo[:, None] * t[None, :])
        VO = ca.DM(np.repeat(vo[:, None], N, 1))
        opti.subject_to(ca.vec(self._y.map(N)(Q[:, 1:], DQ[:, 1:], XO, VO)) <= -self.margin)
        if lim is not None:
            opti.subject_to(opti.bounded(np.repeat(lim.lower[:, None], N, 1), Q[:, 1:],
                                         np.repeat(lim.upper[:, None], N, 1)))
            opti.subject_to(opti.bounded(np.repeat(-lim.velocity[:, None], N, 1), DQ[:, 1:],
                                         np.repeat(lim.velocity[:, None], N, 1)))
        cost = ca.sumsqr(U)
        # the states of the guess, integrated
        qg, dqg = [np.asarray(q0, float)], [np.zeros(n)]
        for k in range(N):
            qg.append(qg[-1] + D * dqg[-1] + 0.5 * D * D * guess[:, k])
            dqg.append(dqg[-1] + D * guess[:, k])
        opti.set_initial(Q, np.array(qg).T)
        opti.set_initial(DQ, np.array(dqg).T)
        opti.subject_to(opti.bounded(np.repeat(h.lb[:, None], N, 1), U, np.repeat(h.ub[:, None], N, 1)))
        opti.minimize(cost * 1e-4)
        opti.set_initial(U, guess)
        opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "max_iter": self.max_iter, "tol": 1e-6,
                                                      "constr_viol_tol": 1e-7, "sb": "yes"})
        try:
            sol = opti.solve()
            return np.asarray(sol.value(U)).reshape(n, N), "Solve_Succeeded"
        except RuntimeError:
            return None, str(opti.stats().get("return_status", "failed"))

    def replay(self, seed: int, k: int, U: np.ndarray) -> tuple[float, float]:
        """(largest y_r, largest joint-limit excursion) of the held inputs at the harness's 1 kHz."""
        h = self.h
        q0, xo0, vo, _, _ = h.scenario(seed, k)
        q, dq, dt = q0.copy(), np.zeros(h.n), h.dt
        worst, lim_ex = -np.inf, 0.0
        lim = h.limits
        for i in range(self.N * self.steps_per):
            u = np.clip(U[:, i // self.steps_per], h.lb, h.ub)
            q, dq = q + dq * dt + 0.5 * u * dt * dt, dq + u * dt
            t = (i + 1) * dt
            vals = h.ev.evaluate(q, dq, [ObjectState(xo0 + vo * t, vo)])
            worst = max(worst, float(np.max(vals.y[(vals.kind == CART) & h.ev.real])))
            if lim is not None:
                lim_ex = max(lim_ex, float(np.max(np.maximum(lim.lower - q, q - lim.upper))),
                             float(np.max(np.abs(dq) - lim.velocity)))
        return worst, lim_ex

    def run(self, seed: int, k: int, tol: float = 1e-3) -> EscapeResult:
        """The oracle's answer for start k of ``seed`` (module docstring)."""
        t0 = time.perf_counter()
        q0, xo0, vo, _, _ = self.h.scenario(seed, k)
        n, N = self.h.n, self.N
        turn = np.zeros((n, N))
        turn[0, : N // 4] = np.where(q0[0] > 0, -1.0, 1.0) * min(-self.h.lb[0], self.h.ub[0]) * 0.5
        best = None
        for guess in (np.zeros((n, N)), turn):
            U, status = self._solve(q0, xo0, vo, guess)
            if U is None:
                best = best or (None, status, np.nan, np.nan)
                continue
            ex, lim_ex = self.replay(seed, k, U)
            best = (U, status, ex, lim_ex)
            if ex <= tol and lim_ex <= 1e-6:
                break
        _, status, ex, lim_ex = best
        ok = bool(np.isfinite(ex) and ex <= tol and lim_ex <= 1e-6)
        return EscapeResult(k, ok, status, float(ex), float(lim_ex), time.perf_counter() - t0)


def main(argv=None) -> int:
    """Command line (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("starts", nargs="*", type=int)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--experiment", default="indy7_invariance_safe")
    ap.add_argument("--leaving", help="a JSON list of start indices (or of objects with a 'k' key)")
    ap.add_argument("--interval", type=float, default=0.01)
    ap.add_argument("--margin", type=float, default=0.02)
    ap.add_argument("--no-joint-limits", action="store_true")
    ap.add_argument("--json", help="write the results here")
    a = ap.parse_args(argv)
    starts = list(a.starts)
    if a.leaving:
        with open(a.leaving) as f:
            starts += [int(s["k"] if isinstance(s, dict) else s) for s in json.load(f)]
    if not starts:
        ap.error("give start indices or --leaving FILE")
    oracle = EscapeOracle(Harness(a.experiment, joint_limits=not a.no_joint_limits), a.interval, a.margin)
    out = []
    for i, k in enumerate(starts):
        r = oracle.run(a.seed, k)
        out.append(r)
        print(f"start {k}: {'escapable' if r.escapable else 'no escape found'} ({r.status}, replay y_r max "
              f"{r.replay_excess_r:+.4f}, limits {r.replay_limit_excess:.1e}, {r.seconds:.1f} s) "
              f"[{i + 1}/{len(starts)}]", flush=True)
    found = sum(r.escapable for r in out)
    print({"starts": len(out), "escapable": found, "no_escape_found": len(out) - found})
    if a.json:
        with open(a.json, "w") as f:
            json.dump([asdict(r) for r in out], f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
