"""The oracle of the invariance controller's decision: :class:`ReferenceDecision` is an
:class:`~invariance.control.invariance_control.InvarianceController` whose ``_decide`` is the plain
numpy version of steps 2.-5. of that module's docstring, one array operation per step and no early
exit (the controller's reference decision before issue 15's review merged its fast and reference
paths into one; kept here, with the preparatory takeover added to its step 2. since, as the independent
implementation the lockstep tests of test_decide_fast.py compare the controller with, bit for bit).
``use_reference`` also makes the controller check the one-row analytic solution's multiplier by
least squares. It never takes the compiled decision (invariance.control.decision_kernel): ``_dk`` is None."""
import numpy as np

from invariance.constraints.constraint_set import ConstraintValues
from invariance.control.invariance_control import InvarianceController, Mode
from invariance.control.qp import SolveStatus


class ReferenceDecision(InvarianceController):
    """The controller with the reference decision (module docstring)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.use_reference = True
        self._dk = None  # always this _decide, never the compiled decision

    def _decide(self, vals: ConstraintValues, u_nom, q, dq, objects, flags):
        """The decision of InvarianceController._decide as it was written first, in plain numpy, one
        array operation per step of the module docstring (the oracle the tests compare it with)."""
        y, A, b, kind = vals.y, vals.A, vals.b, vals.kind
        is_prep, not_prep, is_cart, has_prep, p_idx, p_has, p_none = self._row_masks(kind, vals.partner)
        ydot = A @ u_nom - b
        # a finite ẏ means a finite row of A and a finite b (inf·x and nan propagate); only
        # otherwise (or on overflow) the rows are checked one by one
        if np.isfinite(ydot).all() and np.isfinite(y).all():
            use = None
        else:
            use = np.isfinite(y) & np.all(np.isfinite(A), axis=1) & np.isfinite(b)
            if not use.all():
                flags.append("nonfinite_rows")
                # the inputs are finite (checked in step): a non-finite Cartesian row, or a
                # preparatory row of a pair in contact, is an object at (or numerically inside) its
                # point, the most dangerous case; other non-finite rows are dropped
                broken = ~use & is_cart
                if not broken.any() and (~use & is_prep).any():
                    broken[self._contacts(vals, ~use & is_prep, objects)] = True
                if broken.any():
                    return self._emergency(vals, np.flatnonzero(broken), q, dq, flags)
        inside = y >= 0
        danger = inside & is_cart
        if use is not None:
            danger &= use
        if danger.any():  # inside a danger region: is an object at its point?
            hit = self._contacts(vals, danger, objects)
            if hit.size:
                return self._emergency(vals, hit, q, dq, flags)
        if not self.s.use_preparatory and has_prep:
            use = not_prep if use is None else use & not_prep
        dt = self.s.dt
        pred = self._pred  # the sampled-data margin: y + ε, ε = max(0, y - ŷ⁻) the last step's residual
        if pred is not None and pred.shape == y.shape:
            eps = y - pred
            ye = y + np.maximum(np.where(np.isfinite(eps), eps, 0.0), 0.0)
        else:
            ye = y
        if dt:  # the sampled activation: the nominal input would leave the set within one step
            active = ye + dt * ydot >= 0
        else:  # (5.2.13) as printed
            active = inside & (ydot >= 0)
        if use is not None:
            active &= use
        # --- the right-hand sides: ẏ_i ≤ c_i (module docstring, the sampled-data rule)
        c = self._rates(ye, A, b, use)
        # --- preparatory rows: considered while their repulsive row is enforced (section 5.3.3)
        prow = -1
        rec = self._recovering
        if has_prep and self.s.use_preparatory:
            prep = is_prep if use is None else use & is_prep
            considered = prep & (p_none | active[p_idx] & p_has)
            # the preparatory takeover (H = 0: in I only, section 5.3.3)
            if self.prep_horizon > 0.0 and self._update_takeover(y, ydot, is_cart, is_prep, p_idx, p_has, use):
                considered |= self._takeover
            # the rows some admissible input could push out within one step
            near = (y + dt * self._max_rates(A, b) >= 0) if dt else active
            # recovery lasts until y_p ≤ 0 or the repulsive row is out of one step's reach (hysteresis), ...
            rec &= prep & (y > 0) & (p_none | near[p_idx] & p_has)
            rec |= considered & (y > self.s.prep_violation_tol)  # ... and starts at y_p > tol
            considered |= rec
            active = (active & not_prep) | considered
            # --- dangerous initial state (5.3.29): y_p > 0 is restored as fast as the enforced
            # repulsive rows and the bounds allow, c_p = max(-y_p/dt, ẏ*_p)
            viol = considered & (y > 0)
            if viol.any():
                if dt:  # every repulsive row some admissible input could push out within one step
                    active |= is_cart & near & (True if use is None else use)
                    # a repulsive row no admissible input holds (rate capped by the bounds: it has
                    # lost its authority, e.g. A_r ≈ 0 along a singular direction) is left to the
                    # preparatory rows (section 5.3.3): kept neither in the SOCP nor in the QP
                    lost = active & is_cart & (c > -ye / dt)
                    if lost.any():
                        flags.append("repulsive_rows_lost")
                        active &= ~lost
                rep = active & is_cart
                for i in np.flatnonzero(viol):
                    if vals.prep_repeated[i]:
                        flags.append("lambda1_repeated")
                    best = self._socp_rate(A[i], b[i], A[rep], b[rep] + c[rep], flags)
                    if best > 0:
                        flags.append("prep_rise_unavoidable")  # no admissible input lowers h_p now
                    best += 0.5 * abs(best)  # half the best rate: the QP keeps an interior point
                    c[i] = max(c[i], best) if dt else best  # dt None: -y_p/dt = -inf
            if rec.any():
                prow = int(np.flatnonzero(rec)[np.argmax(y[rec])])
        else:
            rec[:] = False
            self._takeover[:] = False
        idx = np.flatnonzero(active)
        mode_on = Mode.DANGEROUS_INITIAL if prow >= 0 else Mode.CORRECTIVE
        if idx.size == 0:
            u = self._clip(u_nom)
            if (u != u_nom).any():
                flags.append("nominal_clipped")
            return u, Mode.NOMINAL, "none", SolveStatus.SOLVED, idx, -1, 0.0
        rising = c[idx] > 0
        if dt and rising.any() and (rising & (y[idx] >= 0)).any():
            flags.append("rate_capped_by_bounds")  # no admissible input holds a row that is out: it rises
        AI, bI = A[idx], b[idx] + c[idx]  # ẏ = A U - b ≤ c  ⇔  A U ≤ b + c
        nz = np.sqrt((AI * AI).sum(axis=1)) > self.s.zero_row_tol * (1.0 + np.abs(bI))  # ‖A_i‖ (as np.linalg.norm)
        if nz.all():
            k = nz.size
        else:
            flags.append("zero_rows")
            k = int(nz.sum())
            if k == 0:
                u = self._clip(u_nom)
                return u, mode_on, "none", SolveStatus.UNCONTROLLABLE, idx, prow, 0.0
            AI, bI = AI[nz], bI[nz]
        if k > self.n:
            flags.append("more_active_than_dof")
        r = self._correct(u_nom, AI, bI, flags)
        if dt and r.u is not None and np.isfinite(r.u).all():
            # the rows left out because U_nom kept them: does the corrected input push one out?
            out = ~active & (ye + dt * (A @ r.u - b) > 0)
            if use is not None:
                out &= use
            if has_prep and self.s.use_preparatory:
                out &= ~is_prep | considered
            elif has_prep:
                out &= not_prep
            if out.any():
                flags.append("rows_added")
                active |= out
                idx = np.flatnonzero(active)
                AI, bI = A[idx], b[idx] + c[idx]
                keep = np.sqrt((AI * AI).sum(axis=1)) > self.s.zero_row_tol * (1.0 + np.abs(bI))
                r2 = self._correct(u_nom, AI[keep], bI[keep], flags)
                if r2.u is not None and np.isfinite(r2.u).all():
                    r = r2
        return r.u, mode_on, r.solver, (r.status, r.detail), idx, prow, r.solve_time
