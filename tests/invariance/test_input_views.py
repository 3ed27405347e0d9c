"""The packed input layout of the compiled kernels (invariance.codegen.compiler: segments, split,
CompiledFunction.input_views), the one place a kernel's input buffer is cut into its arguments."""
import casadi as ca
import numpy as np
import pytest

from invariance.codegen.compiler import CompiledFunction, segments, split
from invariance.errors import ConfigurationError


def test_segments_are_laid_end_to_end_in_the_given_order():
    assert segments([("q", 6), ("dq", 6), (("params", 0), 4)]) == {"q": (0, 6), "dq": (6, 12), ("params", 0): (12, 16)}
    with pytest.raises(ConfigurationError, match="'q' appears twice"):
        segments([("q", 2), ("q", 3)])


def test_split_gives_views_of_an_array_and_slices_of_a_symbol():
    buf = np.zeros(7)
    v = split(buf, [("a", 2), ("b", 5)])
    v["b"][:] = np.arange(5.0)
    v["a"][:] = -1.0
    assert buf.tolist() == [-1.0, -1.0, 0.0, 1.0, 2.0, 3.0, 4.0]
    z = ca.MX.sym("z", 7)
    s = split(z, [("a", 2), ("b", 5)])
    f = ca.Function("f", [z], [ca.vertcat(ca.sum1(s["a"]), ca.sum1(s["b"]))])
    assert np.asarray(f(buf)).ravel().tolist() == [-2.0, 10.0]


def test_input_views_write_the_arguments_the_call_reads():
    z = ca.MX.sym("z", 5)
    seg = split(z, [("x", 3), ("k", 2)])
    f = ca.Function("dot_k", [z], [ca.vertcat(ca.dot(seg["x"], seg["x"]) * seg["k"][0], seg["k"][1])])
    cf = CompiledFunction(f, compile=False)
    views = cf.input_views([("x", 3), ("k", 2)])
    views["x"][:] = (1.0, 2.0, 3.0)
    views["k"][:] = (2.0, 7.0)
    assert cf.call_buffer().tolist() == [28.0, 7.0]
    assert np.shares_memory(views["x"], cf.input_buffer)
    with pytest.raises(ConfigurationError, match="6 entries in all, its input has 5"):
        cf.input_views([("x", 3), ("k", 3)])
