"""invariance.finite.all_finite: NaN and ±inf anywhere give False, finite arrays True, also when their
sum overflows (the entry-by-entry fallback)."""
import numpy as np

from invariance.finite import all_finite


def test_all_finite():
    a, b = np.ones(3), np.zeros((2, 2))
    assert all_finite(a) and all_finite(a, b)
    for bad in (np.nan, np.inf, -np.inf):
        c = b.copy()
        c[1, 0] = bad
        assert not all_finite(a, c) and not all_finite(c)
    big = np.full(4, 1e308)  # finite, but the sum overflows to inf
    assert all_finite(big) and all_finite(big, -big)
    assert not all_finite(np.array([np.inf]), np.array([-np.inf]))  # inf - inf: NaN, still caught
