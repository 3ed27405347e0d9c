"""Progress of long runs on stderr: tqdm bars with ETA on a terminal, sparse lines in a log.

:class:`Progress` is the ``progress(label, step, total, t)`` callback of
:meth:`sim.Experiment.run` (one bar per label: a controller of a safety run, or a task) and, with
:meth:`Progress.task`, the counter of an outer loop (the experiments of ``invariance regress``).
:class:`Counter` is that outer counter alone: items done of a total, ETA and a status text (the
scenarios of ``invariance sweep`` with the running collision counts).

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


class Counter:
    """Items done of ``total`` with ETA and a status text (module docstring): a tqdm bar on a
    terminal; in a log a line each ``log_every`` items and at the end; nothing when ``quiet``.
    ``initial`` items were done before (a resumed sweep): they count toward done, not the ETA."""

    def __init__(self, desc: str, total: int, *, unit: str = "item", initial: int = 0, log_every: int = 1,
                 quiet: bool = False, stream: IO[str] | None = None, bars: bool | None = None) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.desc, self.total, self.unit = desc, total, unit
        self.done = self.initial = initial
        self.quiet, self.log_every = quiet, max(1, log_every)
        self.status = ""
        isatty = getattr(self.stream, "isatty", None)
        self.bars = (bool(isatty and isatty()) if bars is None else bars) and not quiet
        self._t0 = time.perf_counter()
        self._next_line = initial
        self._bar: Any = None
        if self.bars:
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, desc=desc, unit=unit, file=self.stream, leave=True,
                             dynamic_ncols=True, smoothing=0.1)

    def eta(self) -> float:
        """Seconds left at this session's pace (NaN before its first item)."""
        n = self.done - self.initial
        return (time.perf_counter() - self._t0) * (self.total - self.done) / n if n > 0 else float("nan")

    def set_status(self, status: str) -> None:
        """The text shown after the count (the bar's postfix; the log lines' tail)."""
        self.status = status
        if self._bar is not None:
            self._bar.set_postfix_str(status, refresh=True)

    def advance(self, n: int = 1, status: str | None = None) -> None:
        """``n`` more items done (and the new status text)."""
        self.done += n
        if status is not None:
            self.status = status
        if self.quiet:
            return
        if self._bar is not None:
            self._bar.set_postfix_str(self.status, refresh=False)
            self._bar.update(n)
        elif self.done >= self._next_line or self.done >= self.total:
            self._next_line = self.done + self.log_every
            eta = self.eta()
            tail = "" if self.done >= self.total or eta != eta else f", ETA {eta / 60:.1f} min"
            status = f"; {self.status}" if self.status else ""
            print(f"{self.desc}: {self.done}/{self.total} {self.unit}s{tail}{status}", file=self.stream, flush=True)

    def close(self, complete: bool = False) -> None:
        """Close the bar; with ``complete`` it first counts up to ``total``."""
        if self._bar is not None:
            if complete:
                self._bar.update(self.total - self._bar.n)
            self._bar.close()
            self._bar = None

    def __enter__(self) -> "Counter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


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
        self._outer: Counter | None = None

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
        if self._outer is None:
            self._outer = Counter("experiments", total, unit="exp", stream=self.stream, bars=self.bars)
        outer = self._outer
        if self.bars:
            if outer.status:  # the previous item is done
                outer.advance(1)
            outer.set_status(name)
            return
        eta = outer.eta()
        print(f"[{outer.done + 1}/{total}] {name}" + (f", ETA {eta:.0f} s" if eta == eta else ""),
              file=self.stream, flush=True)
        outer.done += 1  # in a log the items are counted as they start

    def close(self, complete: bool = True) -> None:
        """Close the bars still open; with ``complete`` the outer one counts its last item."""
        for bar in self._bars.values():
            bar.close()
        self._bars.clear()
        if self._outer is not None:
            self._outer.close(complete=complete)
            self._outer = None

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(complete=exc_type is None)
