"""PyBullet, imported once for the whole package, without its ``pybullet build time`` banner.

The C extension prints that line with ``printf`` when it is first imported, to the process's file
descriptor 1, below Python's ``sys.stdout`` (so ``contextlib.redirect_stdout`` cannot catch it,
and when stdout is a pipe it sits in C's buffer until the process exits). :func:`quiet_import`
points descriptors 1 and 2 at ``os.devnull`` while the module initialises and flushes C's buffers
before and after, so the banner goes nowhere and nothing else is lost. Every module of :mod:`sim`
takes PyBullet from here (``from .bullet import pb``).
"""
from __future__ import annotations

import ctypes
import importlib
import os
import sys
from types import ModuleType


def _flush_c_streams() -> None:
    try:
        ctypes.CDLL(None).fflush(None)  # every C stdio stream of the process
    except (OSError, AttributeError):  # no C library to call (not a POSIX libc): nothing buffered there
        pass


def quiet_import(name: str = "pybullet") -> ModuleType:
    """Import ``name`` with file descriptors 1 and 2 silenced during its initialisation."""
    if name in sys.modules:
        return sys.modules[name]
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):
            pass
    _flush_c_streams()
    saved: list[tuple[int, int]] = []
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
    except OSError:
        return importlib.import_module(name)
    try:
        for fd in (1, 2):
            try:
                saved.append((fd, os.dup(fd)))
            except OSError:  # not open: nothing to silence
                continue
            os.dup2(devnull, fd)
        try:
            return importlib.import_module(name)
        finally:
            _flush_c_streams()
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)
    finally:
        os.close(devnull)


pb = quiet_import("pybullet")
