"""One CasADi SX function of a single control point, mapped over P points (CasADi ``map``, a loop in C)
and compiled as one call.

:class:`MappedKernel` stacks P calls of the per-point function into z -> out (inputs packed input
by input: all points of input 0, then of input 1, ...; outputs likewise), compiles it with
:mod:`invariance.codegen.compiler` and exposes views of the shared input buffer. Kernels are
shared per shape in this process (their buffers too: not for concurrent threads) through
:meth:`MappedKernel.get`. Used by the measure twins :mod:`invariance.measures.target_direction_kernel`,
:mod:`invariance.measures.psd_distance_kernel` and the step arithmetic
:mod:`invariance.control.hierarchical_kernel`.
"""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from invariance.codegen.compiler import CompiledFunction, split

_CACHE: dict = {}


def _mapped(one: ca.Function, P: int) -> tuple[ca.Function, list[int], list[int]]:
    """``one`` mapped over P points (CasADi ``map``: a loop in the generated C, so its size and compile
    time do not grow with P) as z -> out; inputs packed input by input (all points of input 0, then
    of input 1, ...), outputs likewise. Returns the function and the input/output sizes."""
    n_in = [one.nnz_in(i) for i in range(one.n_in())]
    n_out = [one.nnz_out(i) for i in range(one.n_out())]
    z = ca.MX.sym("z", P * sum(n_in))
    seg = split(z, [(i, P * s) for i, s in enumerate(n_in)])
    outs = map_points(one, P, [ca.reshape(seg[i], s, P) for i, s in enumerate(n_in)])
    return ca.Function(one.name() + "_map", [z], [ca.vertcat(*[ca.vec(o) for o in outs])]), n_in, n_out


def map_points(one: ca.Function, P: int, args) -> list:
    """``one`` (its inputs and outputs taken dense, column-major) evaluated at P points in one serial
    CasADi ``map`` (the generated C loops over the points): each argument is (numel_in, P) (column p:
    point p) or (nnz_in, 1) (the same for every point); returns the outputs as (nnz_out, P)
    matrices. P = 1 calls the function directly."""
    sym = ca.SX.sym if one.is_a("SXFunction") else ca.MX.sym
    vec_in: list[Any] = [sym(f"a{i}", one.numel_in(i)) for i in range(one.n_in())]
    called: Any = one.call([ca.reshape(v, one.size_in(i)) for i, v in enumerate(vec_in)])
    flat = ca.Function(one.name() + "_vec", vec_in, [ca.vec(ca.densify(o)) for o in called])
    f = flat if P == 1 else flat.map(P, "serial")
    res: Any = f.call(list(args))
    return [ca.reshape(r, one.numel_out(i), P) for i, r in enumerate(res)]


class MappedKernel:
    """One per-point CasADi function mapped over P points, compiled as one call (module docstring)."""

    def __init__(self, one: ca.Function, P: int):
        f, self.n_in, self.n_out = _mapped(one, P)
        self.P = P
        self.compiled = CompiledFunction(f)
        self.ok = self.compiled.mode == "compiled"
        self._in = list(self.compiled.input_views([(i, P * s) for i, s in enumerate(self.n_in)]).values())

    def _run(self, *args) -> list[np.ndarray]:
        for view, a in zip(self._in, args):
            if isinstance(a, np.ndarray) and a.ndim > 1:
                view.reshape(a.shape)[...] = a  # one strided copy, no temporary
            else:
                view[...] = a  # (P,) or a scalar broadcast to all points
        out = self.compiled.call_buffer().copy()
        res, o = [], 0
        for s in self.n_out:
            res.append(out[o:o + self.P * s])
            o += self.P * s
        return res

    @classmethod
    def get(cls, *shape):
        """The kernel of this class for these constructor arguments, built once per process and shared."""
        key = (cls.__name__, *shape)
        if key not in _CACHE:
            _CACHE[key] = cls(*shape)
        return _CACHE[key]
