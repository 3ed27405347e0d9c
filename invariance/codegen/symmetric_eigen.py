"""The eigen-decomposition of a symmetric 3 x 3 matrix as CasADi SX: cyclic Jacobi, a fixed number of
sweeps, so it is straight-line code that can be mapped and compiled with the rest of a kernel
(:mod:`invariance.constraints.constraint_kernel`: the manipulability matrices' eigen-pairs of the
preparatory constraint (A.3.22)-(A.3.24) in the same C call as the rows, instead of numpy's LAPACK eigh
between two calls).

Each rotation annihilates the entry (p, q) (Golub & Van Loan, Matrix Computations, sec. 8.5.2):

    θ = (a_qq - a_pp) / (2 a_pq),   t = sign(θ) / (|θ| + √(θ² + 1))  (t = 1 at θ = 0, t = 0 at a_pq = 0),
    c = 1/√(t² + 1),   s = t c,
    a_pp ← a_pp - t a_pq,   a_qq ← a_qq + t a_pq,   a_pq ← 0,
    a_rp ← c a_rp - s a_rq,   a_rq ← s a_rp + c a_rq   (r the third index),   V ← V J(p, q, θ).

The sweeps visit (0, 1), (0, 2), (1, 2). Jacobi converges quadratically; on 3 x 3 matrices four sweeps
reach LAPACK's accuracy (tests/invariance/test_symmetric_eigen.py: eigenvalues within 1e-14 of
numpy's relative to the largest, also for repeated and nearly repeated eigenvalues), so
:data:`SWEEPS` = 5 keeps one sweep of margin. Only the lower triangle is read (as numpy's ``eigh``, UPLO
'L'). The output is numpy's layout: eigenvalues ascending, eigenvectors as the columns of U, sorted
with their eigenvalues (three compare-and-swap steps). The eigenvectors' signs are the rotations'
(V starts at the identity), not LAPACK's: both are arbitrary, and every quantity of the preparatory
constraint is invariant under u1 → -u1 except on its ridge u_tarᵀu1 = 0, where the rule sign(0) := +1
uses the solver's u1 (:mod:`invariance.measures.psd_distance`).
"""
from __future__ import annotations

import casadi as ca

#: Jacobi sweeps (three rotations each); four reach LAPACK's accuracy on 3 x 3 matrices
SWEEPS = 5


def jacobi_eigen3(A, sweeps: int = SWEEPS) -> tuple[ca.SX, ca.SX]:
    """(λ (3,) ascending, U (3, 3) its eigenvectors as columns) of the symmetric 3 x 3 SX ``A`` (its
    lower triangle), by ``sweeps`` cyclic Jacobi sweeps (module docstring)."""
    a = [[A[max(i, j), min(i, j)] for j in range(3)] for i in range(3)]
    V = [[ca.SX(1.0 if i == j else 0.0) for j in range(3)] for i in range(3)]
    for _ in range(sweeps):
        for p, q in ((0, 1), (0, 2), (1, 2)):
            r = 3 - p - q
            apq = a[p][q]
            zero = apq == 0
            theta = (a[q][q] - a[p][p]) / (2.0 * ca.if_else(zero, 1.0, apq))
            t = ca.sign(theta) / (ca.fabs(theta) + ca.sqrt(theta * theta + 1.0))
            t = ca.if_else(zero, 0.0, ca.if_else(theta == 0, 1.0, t))
            c = 1.0 / ca.sqrt(t * t + 1.0)
            s = t * c
            arp, arq = a[r][p], a[r][q]
            a[p][p] = a[p][p] - t * apq
            a[q][q] = a[q][q] + t * apq
            a[p][q] = a[q][p] = ca.SX(0.0)
            a[r][p] = a[p][r] = c * arp - s * arq
            a[r][q] = a[q][r] = s * arp + c * arq
            for k in range(3):
                vp, vq = V[k][p], V[k][q]
                V[k][p] = c * vp - s * vq
                V[k][q] = s * vp + c * vq
    lam = [a[0][0], a[1][1], a[2][2]]
    cols = [[V[k][j] for k in range(3)] for j in range(3)]
    for i, j in ((0, 1), (1, 2), (0, 1)):  # ascending: three compare-and-swap steps
        swap = lam[i] > lam[j]
        li, lj, ci, cj = lam[i], lam[j], cols[i], cols[j]
        lam[i], lam[j] = ca.if_else(swap, lj, li), ca.if_else(swap, li, lj)
        cols[i] = [ca.if_else(swap, y, x) for x, y in zip(ci, cj)]
        cols[j] = [ca.if_else(swap, x, y) for x, y in zip(ci, cj)]
    return ca.vertcat(*lam), ca.horzcat(*[ca.vertcat(*col) for col in cols])


def eigen3_function(sweeps: int = SWEEPS) -> ca.Function:
    """A (9: a 3 x 3 matrix, column-major) -> λ (3, ascending), U (9: row-major, so its columns are the
    eigenvectors, the layout of numpy's eigh output written into a buffer)."""
    A = ca.SX.sym("A", 9)
    lam, U = jacobi_eigen3(ca.reshape(A, 3, 3), sweeps)
    return ca.Function("eigen3", [A], [lam, ca.vec(U.T)])
