"""Timing of modules.dynamics next to Pinocchio on the same model, measured in the same run.

Run: ``python benchmarks/bench_dynamics.py``. Uses the assembled ModMan 6- and 7-dof arms
(``modules.assemble("modman6")`` / ``"modman7"``) when available, random trees otherwise. Pinocchio's
equivalent of ∂M/∂q is n calls of ``computeRNEADerivatives(q, 0, e_j)`` without gravity
(∂(M e_j)/∂q is column j of ∂M/∂q); one call is reported too. The result is also checked.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from modules import dynamics as dyn  # noqa: E402
from modules.flexible import flexible_inverse_dynamics  # noqa: E402
from modules.pinocchio_model import tree_to_pinocchio  # noqa: E402


def median_time(fn, repeat: int = 15, number: int | None = None) -> float:
    """Median over ``repeat`` runs of the mean time of ``number`` calls, in seconds."""
    if number is None:
        t0 = time.perf_counter()
        fn()
        number = max(1, int(0.02 / max(time.perf_counter() - t0, 1e-7)))
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples)


def robots():
    try:
        from modules import assemble

        return [(name, assemble(name).tree) for name in ("modman6", "modman7")], "assembled ModMan arms"
    except Exception as exc:  # noqa: BLE001 - fall back to random trees, and say so
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "modules"))
        from random_trees import random_tree

        rng = np.random.default_rng(0)
        trees = [(f"random{n}", random_tree(rng, n)) for n in (6, 7)]
        return trees, f"random trees (modules.assemble unavailable: {exc})"


def pin_dM(model, data, q):
    n = model.nv
    g = model.gravity
    model.gravity = pin.Motion.Zero()
    out = np.empty((n, n, n))
    for j, e in enumerate(np.eye(n)):
        pin.computeRNEADerivatives(model, data, q, np.zeros(n), e)
        out[:, :, j] = data.dtau_dq.T  # [k, i, j] = ∂M_ij/∂q_k
    model.gravity = g
    return out


def main() -> None:
    trees, source = robots()
    print(f"robots: {source}")
    print(f"{'robot':9s} {'quantity':28s} {'ours [µs]':>11s} {'pinocchio [µs]':>15s} {'ratio':>8s}")
    for name, tree in trees:
        n = tree.dof
        model = tree_to_pinocchio(tree)
        data = model.createData()
        rng = np.random.default_rng(1)
        q, dq, ddq = rng.uniform(-np.pi, np.pi, n), rng.normal(size=n), rng.normal(size=n)
        err = np.abs(dyn.mass_matrix_derivative(tree, q) - pin_dM(model, data, q)).max()
        rows = [
            ("mass matrix / crba", lambda: dyn.mass_matrix(tree, q), lambda: pin.crba(model, data, q)),
            (
                "inverse dynamics / rnea",
                lambda: dyn.inverse_dynamics(tree, q, dq, ddq),
                lambda: pin.rnea(model, data, q, dq, ddq),
            ),
            (
                "dM/dq / n x RNEA derivs",
                lambda: dyn.mass_matrix_derivative(tree, q),
                lambda: pin_dM(model, data, q),
            ),
            (
                "dM/dq / 1 x RNEA derivs",
                lambda: dyn.mass_matrix_derivative(tree, q),
                lambda: pin.computeRNEADerivatives(model, data, q, dq, ddq),
            ),
            (
                "forward dyn. / aba",
                lambda: dyn.forward_dynamics(tree, q, dq, ddq),
                lambda: pin.aba(model, data, q, dq, ddq),
            ),
            (
                "ID full rotors / rnea",
                lambda: dyn.inverse_dynamics(tree, q, dq, ddq, rotor_model="full"),
                lambda: pin.rnea(model, data, q, dq, ddq),
            ),
            (
                "flexible ID / rnea",
                lambda: flexible_inverse_dynamics(tree, q, dq, ddq, dq, ddq),
                lambda: pin.rnea(model, data, q, dq, ddq),
            ),
        ]
        for label, ours, theirs in rows:
            t_ours, t_pin = median_time(ours), median_time(theirs)
            print(f"{name:9s} {label:28s} {t_ours * 1e6:11.1f} {t_pin * 1e6:15.2f} {t_ours / t_pin:8.0f}")
        print(f"{name:9s} max |dM/dq - pinocchio| = {err:.1e}")


if __name__ == "__main__":
    main()
