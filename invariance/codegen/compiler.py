"""One compiled call: CasADi code generation, gcc, an on-disk cache, and a ctypes entry point.

:func:`compile_function` takes a CasADi Function with one dense vector input and one dense vector
output, generates its C code, and compiles it with the system C compiler into
``$INVARIANCE_CACHE`` (default ``~/.cache/invariance``) under a file named by the SHA-256 of the
generated source, so a constraint set compiled once is loaded in milliseconds afterwards. The
shared object is called through ctypes on preallocated numpy buffers (no CasADi call overhead).
If no compiler is found or compilation fails, the interpreted CasADi Function is used and a
warning is logged. Nothing is written inside the repository. :func:`compile_source` puts a
hand-written C source (the invariance controller's compiled decision) through the same cache.

The cache, per kernel ``key`` (the first 24 hex digits of the SHA-256 of the generated C source,
the compiler flags and :data:`CACHE_FORMAT`):

- ``inv_<key>.so``: the shared object. gcc writes it to a temporary file in the cache directory
  itself (``.inv_<key>.so.<random>.tmp``), which is then ``os.replace``-d onto this name: atomic on
  one file system, and a new inode, so a process that has the old file mapped never sees it change.
- ``inv_<key>.so.sha256``: the SHA-256 of the whole shared object (``sha256sum`` format), written
  atomically after it. Every load checks the file against it first (the file is read once per
  process per library; later loads of the same unchanged file reuse the result). A truncated,
  corrupt or foreign file (hash mismatch, missing or unreadable sidecar) is never given to
  ``ctypes.CDLL``: it is rebuilt, with one warning naming the file; if the rebuild fails too, the
  interpreted function is used (one warning, which names the file and both reasons).
- ``inv_<key>.lock``: a ``filelock`` lock, held while the kernel is built. A process that finds the
  kernel missing or invalid takes it, checks again, and builds only if the kernel is still missing
  or invalid, so two processes (or machines sharing the directory) compiling one kernel at the same
  time run the compiler once; the second waits and loads the first's result.
"""
from __future__ import annotations

import contextlib
import ctypes
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any, Hashable, Iterable

import casadi as ca
import numpy as np

from invariance.cache import atomic_write, cache_dir, cache_lock, stale_temp_files, temp_path
from invariance.errors import CompileError, ConfigurationError, InputShapeError

log = logging.getLogger(__name__)

CFLAGS = ("-O2", "-fPIC", "-shared", "-fno-math-errno")
CACHE_FORMAT = "2"
"""Part of every key: version 2 has the ``.sha256`` sidecars (files of version 1 are never looked up)."""

_verified: dict[str, tuple[int, int, int, int]] = {}
"""Libraries whose hash this process checked: path -> (st_dev, st_ino, st_size, st_mtime_ns)."""


def find_compiler() -> str | None:
    """Path of the C compiler to use ($CC, else gcc, cc or clang on PATH), None if there is none."""
    for cc in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if cc and shutil.which(cc):
            return shutil.which(cc)
    return None


def _sidecar(so: Path) -> Path:
    return so.with_name(so.name + ".sha256")


def _file_sha256(path: Path) -> tuple[str, os.stat_result]:
    """SHA-256 of a file read through one descriptor, with that descriptor's stat."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        st = os.fstat(fh.fileno())
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest(), st


def _stat_id(st: os.stat_result) -> tuple[int, int, int, int]:
    return st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns


def _check_library(so: Path) -> str | None:
    """None if ``so`` is present and matches its ``.sha256`` sidecar, else why not ("missing" if
    there is no file at all). A file this process already checked, unchanged since, is not re-read."""
    try:
        st = so.stat()
    except FileNotFoundError:
        return "missing"
    except OSError as exc:
        return f"unreadable: {exc}"
    if _verified.get(str(so)) == _stat_id(st):
        return None
    try:
        fields = _sidecar(so).read_text().split()
    except FileNotFoundError:
        return f"no hash file {_sidecar(so).name}"
    except (OSError, UnicodeDecodeError) as exc:
        return f"unreadable hash file {_sidecar(so).name}: {exc!r}"
    if len(fields) != 2 or len(fields[0]) != 64 or fields[1] != so.name:  # the name binds it to this key
        return f"hash file {_sidecar(so).name} is not '<sha256>  {so.name}'"
    expected = fields[0].lower()
    try:
        digest, st = _file_sha256(so)
    except OSError as exc:
        return f"unreadable: {exc}"
    if digest != expected:
        return f"SHA-256 {digest[:16]}... does not match {_sidecar(so).name} ({expected[:16]}...)"
    _verified[str(so)] = _stat_id(st)
    return None


def _load_library(so: Path) -> ctypes.CDLL:
    """``ctypes.CDLL`` of a cached library, after :func:`_check_library` (CompileError if invalid)."""
    problem = _check_library(so)
    if problem is not None:
        raise CompileError(f"{so} is not loaded ({problem})")
    return ctypes.CDLL(str(so))


def _compile_into(so: Path, cc: str, src_path: str) -> None:
    """Run the compiler into a temporary file beside ``so``, then move it and its hash into place."""
    tmp_so = temp_path(so)
    try:
        res = subprocess.run([cc, *CFLAGS, src_path, "-o", str(tmp_so), "-lm"], capture_output=True, text=True)
        if res.returncode != 0:
            raise CompileError(f"{cc} failed: {res.stderr[:500].strip()}")
        with open(tmp_so, "rb") as fh:  # on disk before it has a name (a crash leaves no empty .so)
            os.fsync(fh.fileno())
        digest, _ = _file_sha256(tmp_so)
        os.replace(tmp_so, so)  # atomic on one file system; a new inode for processes that map the old
    except BaseException:
        with contextlib.suppress(OSError):
            tmp_so.unlink()
        raise
    atomic_write(_sidecar(so), f"{digest}  {so.name}\n")


def _build_library(fs, names, cc: str | None):
    """Generate C for the functions (one dense vector in, one out, C symbols ``names``), compile
    into the cache (named by the SHA-256 of the source and flags) unless a valid copy is there;
    (path, key). See the module docstring for the layout and its guarantees."""
    if cc is None:
        raise CompileError("no C compiler found (set CC or install gcc)")
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{names[0]}.c", {"with_header": False, "casadi_int": "long long int"})
        for f, cname in zip(fs, names):
            z = ca.MX.sym("z", f.nnz_in(0))
            cg.add(ca.Function(cname, [z], [f(z)]))  # fixed C symbols: the hash sees the graphs only
        src_path = cg.generate(tmp + os.sep)
        return _cached_library(src_path, cc, ", ".join(f"{f.nnz_in(0)} -> {f.nnz_out(0)}" for f in fs))


def _cached_library(src_path: str, cc: str, what: str) -> tuple[Path, str]:
    """The cached shared object of the C source at ``src_path``, compiled unless a valid copy is
    there: (path, key). ``what`` names it in the log. The one cache of the module docstring."""
    src = Path(src_path).read_text()
    key = hashlib.sha256((src + " ".join(CFLAGS) + " format " + CACHE_FORMAT).encode()).hexdigest()[:24]
    d = cache_dir()
    so = d / f"inv_{key}.so"
    if _check_library(so) is None:  # the steady state: no lock, the file read once per process
        return so, key
    with cache_lock(d / f"inv_{key}.lock") as locked:
        problem = _check_library(so)  # another process may have built it while we waited
        if problem is None:
            return so, key
        for stale in stale_temp_files(so) if locked else ():  # left by a process that died building
            with contextlib.suppress(OSError):
                stale.unlink()
        try:
            _compile_into(so, cc, src_path)
        except (CompileError, OSError) as exc:
            if problem != "missing":
                raise CompileError(f"cached kernel {so} rejected ({problem}) and rebuilding it failed: "
                                   f"{exc}") from exc
            raise
        if problem != "missing":
            log.warning("invariance: cached kernel %s rejected (%s); rebuilt it", so, problem)
        log.info("invariance: compiled %s (%s)", so, what)
    return so, key


def compile_source(source: str, name: str, compiler: str | None = None) -> ctypes.CDLL:
    """A hand-written C source (``name`` for the log and the file name) compiled into the same cache
    as the generated kernels (module docstring) and loaded; :class:`~invariance.errors.CompileError`
    without a compiler or if it fails."""
    cc = compiler or find_compiler()
    if cc is None:
        raise CompileError("no C compiler found (set CC or install gcc)")
    with tempfile.TemporaryDirectory() as tmp:
        src_path = os.path.join(tmp, f"{name}.c")
        Path(src_path).write_text(source)
        so, _ = _cached_library(src_path, cc, name)
    return _load_library(so)


def segments(sizes: Iterable[tuple[Hashable, int]]) -> dict[Any, tuple[int, int]]:
    """(start, stop) of each named segment of a packed vector, the segments laid end to end in the
    order given: ``[("q", 6), ("dq", 6)]`` -> ``{"q": (0, 6), "dq": (6, 12)}``."""
    out, o = {}, 0
    for name, size in sizes:
        if name in out:
            raise ConfigurationError(f"segment {name!r} appears twice in the packed layout")
        out[name] = (o, o + int(size))
        o += int(size)
    return out


def split(v, sizes: Iterable[tuple[Hashable, int]]) -> dict:
    """``v[start:stop]`` of each named segment of :func:`segments` (slices of a CasADi symbol, or
    views of a numpy array): the one place a kernel's packed input is cut into its arguments."""
    return {name: v[a:b] for name, (a, b) in segments(sizes).items()}


class CompiledFunction:
    """z (dense vector) -> out (dense vector) through a compiled CasADi function, or interpreted.

    ``mode`` is ``"compiled"`` or ``"interpreted"``; ``path`` the shared object (compiled).
    ``input_buffer`` (optional): a contiguous float64 array whose first ``n_in`` entries are used
    as the input (so two functions can read one packed buffer without copies).
    """

    def __init__(self, f: ca.Function, compile: bool = True, compiler: str | None = None,
                 input_buffer: np.ndarray | None = None):
        if f.n_in() != 1 or f.n_out() != 1:
            raise ConfigurationError(f"CompiledFunction needs one input and one output, {f.name()} has "
                                     f"{f.n_in()} and {f.n_out()}")
        self.f = f
        self.n_in = f.nnz_in(0)
        self.n_out = f.nnz_out(0)
        if f.sparsity_in(0).nnz() != f.size1_in(0) * f.size2_in(0) or \
                f.sparsity_out(0).nnz() != f.size1_out(0) * f.size2_out(0):
            raise ConfigurationError(f"CompiledFunction needs dense input and output ({f.name()} is sparse)")
        self._out = np.zeros(self.n_out)
        if input_buffer is not None:
            if input_buffer.dtype != np.float64 or not input_buffer.flags.c_contiguous or input_buffer.size < self.n_in:
                raise InputShapeError("input_buffer", f"(>= {self.n_in},) contiguous float64",
                                      f"{input_buffer.shape} {input_buffer.dtype}"
                                      f"{'' if input_buffer.flags.c_contiguous else ' non-contiguous'}",
                                      "CompiledFunction")
            self._in = input_buffer.reshape(-1)[:self.n_in]
        else:
            self._in = np.zeros(self.n_in)
        self.mode, self.path, self.key = "interpreted", None, None
        if compile:
            try:
                self._compile(compiler or find_compiler())
            except Exception as exc:  # noqa: BLE001 - any failure falls back, with the reason logged
                log.warning("invariance: compiled evaluation unavailable (%s); using the interpreted "
                            "CasADi function (slower)", exc)
                self.mode = "interpreted"

    def _compile(self, cc: str | None):
        so, key = _build_library([self.f], ["inv_fn"], cc)
        self._bind(so, "inv_fn")
        self.mode, self.path, self.key = "compiled", so, key

    @classmethod
    def group(cls, fs, compile: bool = True, compiler: str | None = None, shared_input: bool = True):
        """Several functions compiled into one shared object (one cache entry, one gcc run);
        with ``shared_input`` all read the input buffer of the first (the largest input)."""
        fs = list(fs)
        first = cls(fs[0], compile=False)
        rest = [cls(f, compile=False, input_buffer=first._in if shared_input else None) for f in fs[1:]]
        out = [first] + rest
        if compile:
            try:
                names = [f"inv_fn{i}" for i in range(len(fs))]
                so, key = _build_library(fs, names, compiler or find_compiler())
                for cf, name in zip(out, names):
                    cf._bind(so, name)
                    cf.mode, cf.path, cf.key = "compiled", so, key
            except Exception as exc:  # noqa: BLE001 - any failure falls back, with the reason logged
                log.warning("invariance: compiled evaluation unavailable (%s); using the interpreted "
                            "CasADi function (slower)", exc)
                for cf in out:
                    cf.mode = "interpreted"
        return out

    def _bind(self, so: Path, cname: str):
        lib = _load_library(so)
        ll = ctypes.c_longlong
        work = getattr(lib, f"{cname}_work")
        work.argtypes = [ctypes.POINTER(ll)] * 4
        sz = [ll(0) for _ in range(4)]
        if work(*[ctypes.byref(s) for s in sz]) != 0:
            raise CompileError(f"{so}: work-size query of {cname} failed")
        sz_arg, sz_res, sz_iw, sz_w = (max(int(s.value), 1) for s in sz)
        self._lib = lib
        self._fn = getattr(lib, cname)
        dp = ctypes.POINTER(ctypes.c_double)
        self._fn.argtypes = [ctypes.POINTER(dp), ctypes.POINTER(dp), ctypes.POINTER(ll), dp, ctypes.c_int]
        self._fn.restype = ctypes.c_int
        self._iw = np.zeros(sz_iw, dtype=np.int64)
        self._w = np.zeros(sz_w)
        self._arg = (dp * sz_arg)()
        self._res = (dp * sz_res)()
        self._arg[0] = self._in.ctypes.data_as(dp)
        self._res[0] = self._out.ctypes.data_as(dp)
        self._iw_p = self._iw.ctypes.data_as(ctypes.POINTER(ll))
        self._w_p = self._w.ctypes.data_as(dp)

    @property
    def input_buffer(self) -> np.ndarray:
        """Write the input here and call :meth:`call_buffer` to skip one copy."""
        return self._in

    def input_views(self, sizes: Iterable[tuple[Hashable, int]]) -> dict:
        """Named views of :attr:`input_buffer`, the segments (name, size) laid end to end from its
        start (:func:`split`; the kernel writes its arguments there, then :meth:`call_buffer`)."""
        sizes = list(sizes)
        total = sum(int(size) for _, size in sizes)
        if total > self.n_in:
            raise ConfigurationError(f"input segments of {self.f.name()}: {total} entries in all, its input "
                                     f"has {self.n_in}")
        return split(self._in, sizes)

    @property
    def output_buffer(self) -> np.ndarray:
        """The (reused) output buffer :meth:`call_buffer` fills: the last evaluation's values, in place
        until the next call (a compiled consumer reads them there without a copy)."""
        return self._out

    def call_buffer(self) -> np.ndarray:
        """Evaluate at :attr:`input_buffer`; returns the (reused) output buffer."""
        if self.mode == "compiled":
            if self._fn(self._arg, self._res, self._iw_p, self._w_p, 0) != 0:
                raise CompileError(f"compiled function {self.path} returned an error")
            return self._out
        self._out[:] = np.asarray(self.f(self._in)).ravel()
        return self._out

    def __call__(self, z) -> np.ndarray:
        """f(z) as a new array (copies z into the input buffer and the output out of the reused one)."""
        self.input_buffer[:] = np.asarray(z, dtype=float).ravel()
        return self.call_buffer().copy()
