"""The compiled 3 x 3 symmetric eigen-decomposition (invariance.codegen.symmetric_eigen) against numpy's
LAPACK eigh: eigenvalues, eigenvectors up to sign, orthonormality, residual; repeated, nearly repeated,
zero, diagonal and rank-one matrices (the manipulability matrices J Jᵀ of a point at a singularity)."""
import casadi as ca
import numpy as np
import pytest

from invariance.codegen.symmetric_eigen import SWEEPS, eigen3_function


def _matrices(rng, count):
    out = []
    for k in range(count):
        J = rng.normal(size=(3, 7)) * rng.uniform(1e-3, 3.0)
        kind = k % 8
        if kind == 1:  # two singular values nearly equal
            J[2] = J[1] * (1 + 1e-9 * rng.normal())
        elif kind == 2:  # rank one (a point at a singularity of two directions)
            J = np.outer(rng.normal(size=3), rng.normal(size=7))
        elif kind == 3:  # rank two
            J[2] = 0.3 * J[0] - 1.2 * J[1]
        A = J @ J.T
        if kind == 4:
            A = np.diag(rng.uniform(0.0, 2.0, 3))  # already diagonal (every rotation is t = 0)
        elif kind == 5:
            A = np.eye(3) * rng.uniform(0.1, 2.0)  # a triple eigenvalue
        elif kind == 6:
            Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            A = Q @ np.diag([1.0, 1.0, 1.0 + 1e-12]) @ Q.T  # a double eigenvalue up to 1e-12, rotated
        elif kind == 7:
            A = np.zeros((3, 3))
        out.append(A)
    return out


@pytest.mark.parametrize("sweeps", [4, SWEEPS])
def test_jacobi_equals_lapack_on_hard_matrices(sweeps):
    """Eigenvalues within 1e-14 of numpy's (relative to the largest), eigenpairs with residual
    ‖A u - λ u‖ ≤ 1e-14 ‖A‖, U orthonormal to 1e-14, ascending; each eigenvector equal to numpy's up to
    sign where its eigenvalue is simple (gap ≥ 1e-6 of the largest)."""
    f = eigen3_function(sweeps)
    rng = np.random.default_rng(0)
    for A in _matrices(rng, 800):
        lam, Uc = f(A.ravel(order="F"))
        lam = np.array(lam).ravel()
        U = np.array(Uc).reshape(3, 3)  # row-major: columns are the eigenvectors
        l0, U0 = np.linalg.eigh(A)
        scale = max(np.abs(l0).max(), 1e-300)
        assert np.all(np.diff(lam) >= 0), lam
        assert np.abs(lam - l0).max() <= 1e-14 * scale + 1e-300, (A, lam, l0)
        assert np.abs(U.T @ U - np.eye(3)).max() <= 1e-14
        assert np.abs(A @ U - U * lam).max() <= 1e-14 * scale + 1e-300
        for j in range(3):
            gaps = [abs(l0[j] - l0[i]) for i in range(3) if i != j]
            if min(gaps) >= 1e-6 * scale:
                assert min(np.abs(U[:, j] - U0[:, j]).max(), np.abs(U[:, j] + U0[:, j]).max()) <= 1e-9


def test_jacobi_reads_the_lower_triangle_and_is_one_compiled_graph():
    """Only the lower triangle is read (numpy's eigh, UPLO 'L'); the function is straight-line SX (no
    loops or calls at run time: it maps and compiles with a kernel)."""
    f = eigen3_function()
    rng = np.random.default_rng(1)
    J = rng.normal(size=(3, 6))
    A = J @ J.T
    B = np.tril(A) + np.triu(rng.normal(size=(3, 3)), 1)  # garbage above the diagonal
    np.testing.assert_array_equal(np.array(f(A.ravel(order="F"))[0]), np.array(f(B.ravel(order="F"))[0]))
    assert f.is_a("SXFunction") and f.n_instructions() < 2000
    assert isinstance(f(ca.DM(A.ravel(order="F")))[0], ca.DM)
