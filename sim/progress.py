"""Progress of long runs on stderr: tqdm bars with ETA on a terminal, sparse lines in a log.

:class:`Progress` is the ``progress(label, step, total, t)`` callback of
:meth:`sim.Experiment.run` (one bar per label: a controller of a safety run, or a task) and, with
:meth:`Progress.task`, the counter of an outer loop (the experiments of ``invariance regress``).

- stderr a terminal: one `tqdm <https://tqdm.github.io>`_ bar per label (steps, rate, elapsed
  and ETA, the simulated time), left on screen when done; the outer counter is a bar above them;
- stderr not a terminal (CI logs, ``2> file``): no carriage-return redraws, only a line at every
  quarter of a label's steps and one when it ends (``[label]  50%  t = 1.500 s  3.1 s elapsed,
  ETA 3.1 s``), and one line per outer item;
- ``quiet=True``: nothing.
"""
from __future__ import annotations

import sys
import time
from typing import IO, Any

#: the fractions of a label's steps at which a log line is printed (besides its end)
LOG_FRACTIONS = (0.25, 0.5, 0.75)


class Progress:
    """Progress display (module docstring); a context manager that closes its bars."""

    def __init__(self, quiet: bool = False, stream: IO[str] | None = None, bars: bool | None = None,
                 leave: bool = True) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.quiet = quiet
        self.leave = leave  # a label's finished bar stays on screen
        isatty = getattr(self.stream, "isatty", None)
        self.bars = (bool(isatty and isatty()) if bars is None else bars) and not quiet
        self._bars: dict[str, Any] = {}
        self._start: dict[str, float] = {}
        self._logged: dict[str, int] = {}
        self._outer: Any = None
        self._outer_count = 0
        self._outer_total = 0
        self._outer_start = 0.0

    # ------------------------------------------------------------------ per-label steps
    def __call__(self, label: str, k: int, n: int, t: float) -> None:
        """Step ``k`` of ``n`` of ``label`` done, at simulated time ``t`` [s]."""
        if self.quiet or n <= 0:
            return
        if self.bars:
            self._bar_update(label, k, n, t)
        else:
            self._log_update(label, k, n, t)

    def _bar_update(self, label: str, k: int, n: int, t: float) -> None:
        from tqdm import tqdm

        bar = self._bars.get(label)
        if bar is None:
            bar = tqdm(total=n, desc=label, unit="step", file=self.stream, leave=self.leave, dynamic_ncols=True,
                       smoothing=0.1)
            self._bars[label] = bar
        bar.set_postfix_str(f"t = {t:.3f} s", refresh=False)
        bar.update(k - bar.n)
        if k >= n:  # done: the next run with this label (another experiment) gets a new bar
            self._bars.pop(label).close()

    def _log_update(self, label: str, k: int, n: int, t: float) -> None:
        now = time.perf_counter()
        start = self._start.setdefault(label, now)
        level = sum(k >= f * n for f in LOG_FRACTIONS) + (k >= n)
        if level <= self._logged.get(label, 0):
            return
        self._logged[label] = level
        elapsed = now - start
        if k >= n:
            self._start.pop(label)
            self._logged.pop(label)
        eta = elapsed * (n - k) / k if k else float("nan")
        tail = f"{elapsed:.1f} s" if k >= n else f"{elapsed:.1f} s elapsed, ETA {eta:.1f} s"
        print(f"  [{label}] {100 * k // n:3d}%  t = {t:.3f} s  {tail}", file=self.stream, flush=True)

    # ------------------------------------------------------------------ outer counter
    def task(self, name: str, total: int) -> None:
        """The outer loop starts item ``name`` (one of ``total``): the ``regress`` experiments."""
        if self.quiet:
            return
        self._outer_total = total
        if self.bars:
            from tqdm import tqdm

            if self._outer is None:
                self._outer = tqdm(total=total, desc="experiments", unit="exp", file=self.stream, leave=True,
                                   dynamic_ncols=True)
            else:
                self._outer.update(1)
            self._outer.set_postfix_str(name)
            return
        now = time.perf_counter()
        if self._outer_count == 0:
            self._outer_start = now
        done = self._outer_count
        eta = f", ETA {(now - self._outer_start) * (total - done) / done:.0f} s" if done else ""
        print(f"[{done + 1}/{total}] {name}{eta}", file=self.stream, flush=True)
        self._outer_count += 1

    def close(self, complete: bool = True) -> None:
        """Close the bars still open; with ``complete`` the outer one counts its last item."""
        for bar in self._bars.values():
            bar.close()
        self._bars.clear()
        if self._outer is not None:
            if complete:
                self._outer.update(self._outer_total - self._outer.n)
            self._outer.close()
            self._outer = None

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(complete=exc_type is None)
