"""The fast paths of the control step against their references: the mapped constraint kernel (one
per-point function, CasADi ``map``) against the Pinocchio + numpy pair path, its generated code not
growing with the points, and the invariance controller's box rates against the where-chain."""
import os
import tempfile

import casadi as ca
import numpy as np
import pytest

from invariance.constraints.constraint_set import ConstraintSet
from invariance.constraints.danger_fields import kinetostatic_danger_field
from invariance.constraints.preparatory import PreparatoryConstraint
from invariance.control.invariance_control import InvarianceController, InvarianceSettings
from invariance.measures.control_points import ControlPoint
from invariance.objects import ObjectState


def _points(model, P):
    rng = np.random.default_rng(1)
    return [ControlPoint(link=1 + i % model.nv, offset=tuple(rng.uniform(-0.1, 0.1, 3)), name=f"p{i}")
            for i in range(P)]


def _cset(model, P, K=2):
    df = kinetostatic_danger_field(k1=0.05, k2=0.05)
    df2 = kinetostatic_danger_field(k1=0.1, k2=0.02, name="far_field")
    cs = ConstraintSet(model, _points(model, P), K)
    cs.add(df).add(PreparatoryConstraint(df, lam_tar=2.0, weight="kinematic"))
    cs.add(df2, points=[0, P - 1], objects=[1]).add(PreparatoryConstraint(df2, weight="dynamic"),
                                                    points=[0, P - 1], objects=[1])
    return cs


@pytest.mark.parametrize("P", [1, 7])
def test_mapped_kernel_equals_pair_path(indy7, P):
    """y, A, b, the λ1-repeated flags and the point motion of the mapped kernel = the reference path,
    for points on every link, two objects and constraints on subsets of the pairs."""
    fast, ref = _cset(indy7, P).build(), _cset(indy7, P).build(kernel=False)
    assert fast.path == "kernel" and ref.path == "pairs"
    rng = np.random.default_rng(5)
    for _ in range(4):
        q, dq = rng.uniform(-2, 2, indy7.nv), rng.uniform(-1, 1, indy7.nv)
        obs = [ObjectState(rng.uniform(-0.5, 0.5, 3) + [0.3, 0, 0.5], rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3))
               for _ in range(2)]
        for inp in ("acceleration", "torque"):
            a, b = fast.evaluate(q, dq, obs, input=inp), ref.evaluate(q, dq, obs, input=inp)
            for f in ("y", "A", "b"):
                x, r = getattr(a, f), getattr(b, f)
                assert np.abs(x - r).max() <= 1e-10 * max(1.0, np.abs(r).max()), (f, inp)
            assert (a.prep_repeated == b.prep_repeated).all()
        for f in ("positions", "velocities", "Jv", "Jdot_v", "Jdot_dq"):
            assert np.allclose(getattr(a.motion, f), getattr(b.motion, f), rtol=0, atol=1e-12), f


def _source_size(F) -> int:
    with tempfile.TemporaryDirectory() as d:
        cg = ca.CodeGenerator("k.c", {"with_header": False})
        cg.add(F)
        with open(cg.generate(d + os.sep)) as fh:
            return len(fh.read())


def test_generated_code_does_not_grow_with_points(indy7):
    """The kernel's C source at 40 points is less than twice that at 2 (unrolled it was ~20 times)."""
    small = _source_size(_cset(indy7, 2).build(compile=False).function)
    large = _source_size(_cset(indy7, 40).build(compile=False).function)
    assert large < 2 * small, (small, large)


@pytest.mark.parametrize("bounds", [(-5.0, 7.0), (np.array([-1, -2, -3, -4, -5, -6.0]), 3.0), (None, 2.0)])
def test_box_rates_equal_the_where_chain(indy7, bounds):
    """ẏ_min and ẏ_max from the shared products (finite bounds: A mid ∓ |A| half) = the where-chain of
    the reference to rounding (a sum in another order: within 1e-14 of the row's scale Σ|A_ij| max(|lb_j|,
    |ub_j|) + |b_i|), also for zero entries of A; infinite bounds take the where-chain itself (bit for bit)."""
    ev = _cset(indy7, 2).build(compile=False)
    ctl = InvarianceController(ev, lambda q, dq, t: np.zeros(6),
                               InvarianceSettings(accel_lower=bounds[0], accel_upper=bounds[1]))
    rng = np.random.default_rng(2)
    A = rng.normal(size=(9, 6))
    A[rng.random(A.shape) < 0.3] = 0.0
    b, y = rng.normal(size=9), rng.normal(size=9)
    lb, ub = ctl.lb, ctl.ub
    with np.errstate(invalid="ignore"):
        lo = np.where(A > 0, A * lb, np.where(A < 0, A * ub, 0.0)).sum(axis=1) - b
        hi = np.where(A > 0, A * ub, np.where(A < 0, A * lb, 0.0)).sum(axis=1) - b
    lo = np.where(np.isfinite(lo), lo, -np.inf)
    hi = np.where(np.isnan(hi), np.inf, hi)
    c = ctl._rates(y, A, b, None)
    finite = bool(np.isfinite(lb).all() and np.isfinite(ub).all())
    assert (ctl._prod is not None) == finite
    if not finite:
        assert np.array_equal(c, np.maximum(-y / ctl.s.dt, lo))
        assert np.array_equal(ctl._max_rates(A, b), hi)
        return
    scale = np.abs(A) @ np.maximum(np.abs(lb), np.abs(ub)) + np.abs(b)
    assert np.all(np.abs(c - np.maximum(-y / ctl.s.dt, lo)) <= 1e-14 * scale)
    assert np.all(np.abs(ctl._max_rates(A, b) - hi) <= 1e-14 * scale)
    assert not np.array_equal(lo, hi)  # the two extremes are not confused
