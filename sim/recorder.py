"""Per-step recording of a simulation: numpy arrays, a time-series CSV (Parquet on request), metrics.json.

Columns (one row per control step, in order of first appearance):

- ``t`` [s]; ``q_i``, ``dq_i``, ``u_i`` (command) for joint i = q index;
- ``d_<object>`` signed robot-object distance [m] (inf = beyond the measurer's max distance),
  ``contact_<object>`` (0/1);
- ``p_<point>_x|y|z`` control-point world positions [m]; ``o_<object>_x|y|z`` object positions;
- with sensing (:mod:`sim.sensing`): ``seen_<object>_x|y|z`` the position the controller was given
  (NaN before the first delivery); with dynamic actuation (:mod:`sim.joint_control.servo`):
  ``tracking_error`` = ‖q_r - q‖∞ [rad] between the joint reference and the measured q;
- ``control_time`` wall time of the controller call [s];
- every controller quantity of the info dict (V_r, mu, omega1, omega2, active constraints, solve
  time, ...): a number or bool -> one column ``<key>``; a numeric numpy array (keep its size
  fixed) -> columns ``<key>_0``, ``<key>_1``, ...; a string -> a text column; a list, tuple or
  set (e.g. the indices of the active constraints) -> a text column, items joined with ``;``
  ("" when empty). A key missing in a row is NaN (or "" for text).

:meth:`Recorder.from_series` builds a recorder from named column arrays (one row per index of
their first axis; the time series of the motion and joint-control tasks): arrays of more than one
dimension become numbered columns, as above.

CSV numbers are written with :data:`CSV_DIGITS` = 9 significant digits (``format(x, ".9g")``:
relative error below 5e-9, far below anything a plot or a metric resolves, half the size of
``repr``'s 17 digits; ``nan``, ``inf`` as such); the metrics are computed from the recorded float64
values in memory, never from the file. Parquet (float64, exact) is written on request
(``write(..., parquet=True)``, ``invariance run --parquet``) and needs the ``parquet`` extra
(``pip install 'invariance[parquet]'``: pyarrow); without it that request is an error, never a
silent skip.

Metrics (:meth:`Recorder.metrics`): each row stands for one step of duration dt (the median time
increment unless given), so "time in state" = dt x (number of rows in that state).

- ``min_distance`` over all objects and rows (null if never within the measured range), its time
  and object; ``collision``: any contact flag set (or a distance <= 0), ``first_contact_time``;
- ``time_in_danger`` / ``time_in_emergency`` for distance thresholds (rows with min distance <
  threshold; danger includes emergency) and/or for a controller quantity ``danger_key`` (e.g.
  "V_r": rows with value >= level);
- ``max_joint_speed`` (max |dq_i|) and its joint;
- ``control_time_mean``, ``control_time_p99``, ``control_time_max`` [s].
Non-finite numbers are written to JSON as null.
"""
from __future__ import annotations

import csv
import json
import logging
import math
import os
from numbers import Number
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike

from .errors import ExperimentError

log = logging.getLogger(__name__)

#: significant digits of the numbers in timeseries.csv
CSV_DIGITS = 9
_CSV_FORMAT = f".{CSV_DIGITS}g"
PARQUET_HINT = "Parquet output needs pyarrow: pip install 'invariance[parquet]'"


class ParquetUnavailableError(ExperimentError, ImportError):
    """Parquet output was asked for but pyarrow (the ``parquet`` extra) is not installed."""


def require_parquet() -> None:
    """Raise :class:`ParquetUnavailableError` unless pyarrow is importable."""
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        raise ParquetUnavailableError(PARQUET_HINT) from None


def _is_number(x: Any) -> bool:
    return isinstance(x, (Number, np.number, np.bool_)) and not isinstance(x, complex)


def _flatten(key: str, value: Any, out: dict[str, Any]) -> None:
    if value is None:
        return
    if _is_number(value):
        out[key] = float(value)
        return
    if isinstance(value, str):
        out[key] = value
        return
    if isinstance(value, (list, tuple, set, frozenset)):  # e.g. active constraint indices
        out[key] = ";".join(str(x) for x in value)
        return
    arr = np.asarray(value)
    if arr.dtype.kind in "biuf" and arr.ndim >= 1:
        for i, x in enumerate(arr.reshape(-1)):
            out[f"{key}_{i}"] = float(x)
    elif arr.dtype.kind in "biuf":
        out[key] = float(arr)
    else:
        out[key] = ";".join(str(x) for x in np.ravel(arr))


class Recorder:
    """Collects rows; see the module docstring for the columns and metrics."""

    def __init__(self, dt: float | None = None) -> None:
        self.dt = dt
        self._rows: list[dict[str, Any]] = []
        self._columns: dict[str, None] = {}  # ordered set
        self._text_columns: set[str] = set()
        self._info_keys: dict[str, None] = {}
        self._arrays: dict[str, np.ndarray] | None = None  # arrays() of the rows so far (dropped on append)

    def __len__(self) -> int:
        return len(self._rows)

    @classmethod
    def from_series(cls, series: Mapping[str, Any], dt: float | None = None) -> "Recorder":
        """One row per index of the arrays' first axis (all of the same length); see the module docstring."""
        arrays = {str(k): np.atleast_1d(np.asarray(v)) for k, v in series.items()}
        lengths = {k: len(a) for k, a in arrays.items()}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"series of different lengths: {lengths}")
        rec = cls(dt)
        for i in range(next(iter(lengths.values()), 0)):
            row: dict[str, Any] = {}
            for k, a in arrays.items():
                _flatten(k, a[i], row)
            rec._append(row)
        return rec

    def record(self, t: float, q: ArrayLike, dq: ArrayLike, command: ArrayLike | None = None,
               *, distances: Mapping[str, float] | None = None, contacts: Mapping[str, bool] | None = None,
               points: Mapping[str, ArrayLike] | None = None,
               objects: Mapping[str, ArrayLike] | None = None, control_time: float | None = None,
               info: Mapping[str, Any] | None = None, seen: Mapping[str, ArrayLike] | None = None,
               tracking_error: float | None = None) -> None:
        """Append one row."""
        row: dict[str, Any] = {"t": float(t)}
        _flatten("q", np.asarray(q, dtype=float), row)
        _flatten("dq", np.asarray(dq, dtype=float), row)
        if command is not None:
            _flatten("u", np.asarray(command, dtype=float), row)
        for name, d in (distances or {}).items():
            row[f"d_{name}"] = float(d)
        for name, c in (contacts or {}).items():
            row[f"contact_{name}"] = float(bool(c))
        for name, p in (points or {}).items():
            for axis, x in zip("xyz", np.asarray(p, dtype=float)):
                row[f"p_{name}_{axis}"] = float(x)
        for name, p in (objects or {}).items():
            for axis, x in zip("xyz", np.asarray(p, dtype=float)):
                row[f"o_{name}_{axis}"] = float(x)
        for name, p in (seen or {}).items():
            for axis, x in zip("xyz", np.asarray(p, dtype=float)):
                row[f"seen_{name}_{axis}"] = float(x)
        if tracking_error is not None:
            row["tracking_error"] = float(tracking_error)
        if control_time is not None:
            row["control_time"] = float(control_time)
        extra: dict[str, Any] = {}
        for key, value in (info or {}).items():
            _flatten(str(key), value, extra)
        clash = sorted(set(extra) & set(row))
        if clash:
            raise ValueError(f"info keys {clash} clash with recorded columns; rename them")
        for k in extra:
            self._info_keys[k] = None
        row.update(extra)
        self._append(row)

    @classmethod
    def from_csv(cls, path: str | os.PathLike, dt: float | None = None) -> "Recorder":
        """The rows of a time-series CSV as :meth:`to_csv` writes it: a column whose every cell is a
        number (``nan``, ``inf`` included) is numeric, any other a text column ("" = empty)."""
        path = Path(path)
        with path.open(newline="") as f:
            reader = csv.reader(f)
            try:
                header = next(reader)
            except StopIteration:
                raise ValueError(f"{path}: empty file, expected a header line") from None
            cells = list(reader)
        for i, line in enumerate(cells, start=2):
            if len(line) != len(header):
                raise ValueError(f"{path}:{i}: {len(line)} cells, the header has {len(header)}")
        columns: list[list[Any]] = [list(c) for c in zip(*cells)] if cells else [[] for _ in header]
        for j, col in enumerate(columns):
            try:
                columns[j] = [float(x) for x in col]
            except ValueError:
                pass  # a text column
        rec = cls(dt)
        for k, col in zip(header, columns):  # the file's column order, whatever the first row holds
            rec._columns.setdefault(k, None)
            if col and isinstance(col[0], str):
                rec._text_columns.add(k)
        for i in range(len(cells)):
            rec._append({k: col[i] for k, col in zip(header, columns)
                         if not (isinstance(col[i], str) and col[i] == "")})
        return rec

    def _append(self, row: dict[str, Any]) -> None:
        for k, v in row.items():
            self._columns.setdefault(k, None)
            if isinstance(v, str):
                self._text_columns.add(k)
        self._rows.append(row)
        self._arrays = None

    # ------------------------------------------------------------------ arrays
    @property
    def columns(self) -> list[str]:
        """Column names in the order of their first appearance."""
        return list(self._columns)

    def arrays(self) -> dict[str, np.ndarray]:
        """Column name -> array over rows (float64 with NaN for gaps; text columns as str arrays).

        Built once per row count (the metrics, plots and sweeps read them several times) and
        shared: the arrays are read-only (copy one to change it); the dict is a new one per call."""
        if self._arrays is None:
            out = {}
            for k in self._columns:
                if k in self._text_columns:
                    a = np.array([str(r.get(k, "")) for r in self._rows], dtype=object)
                else:
                    a = np.array([r.get(k, np.nan) for r in self._rows], dtype=float)
                a.setflags(write=False)
                out[k] = a
            self._arrays = out
        return dict(self._arrays)

    def matrix(self, prefix: str) -> np.ndarray:
        """Rows x n array of the numbered columns ``<prefix>_0..`` (e.g. "q", "dq", "u")."""
        cols = [k for k in self._columns if k.startswith(prefix + "_") and k[len(prefix) + 1:].isdigit()]
        cols.sort(key=lambda k: int(k[len(prefix) + 1:]))
        a = self.arrays()
        return np.stack([a[k] for k in cols], axis=1) if cols else np.zeros((len(self), 0))

    # ------------------------------------------------------------------ files
    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the time series as CSV (header + one line per row)."""
        path = Path(path)
        cols = self.columns
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(cols)
            for r in self._rows:
                w.writerow([self._cell(r.get(k), k) for k in cols])
        return path

    def _cell(self, v: Any, key: str) -> str:
        if v is None:
            return "" if key in self._text_columns else "nan"
        return v if isinstance(v, str) else format(float(v), _CSV_FORMAT)

    def to_parquet(self, path: str | os.PathLike) -> Path:
        """Write the time series as Parquet (float64 columns, text columns as strings); needs the
        ``parquet`` extra (:class:`ParquetUnavailableError` otherwise)."""
        require_parquet()
        import pyarrow as pa
        import pyarrow.parquet as pq

        arrays = self.arrays()
        table = pa.table({k: (v.astype(str) if v.dtype == object else v) for k, v in arrays.items()})
        pq.write_table(table, str(path))
        return Path(path)

    def write(self, out_dir: str | os.PathLike, metrics: Mapping[str, Any] | None = None,
              parquet: bool = False, **thresholds: Any) -> dict[str, Path]:
        """Write timeseries.csv, metrics.json and, with ``parquet``, timeseries.parquet into out_dir.

        metrics.json holds ``metrics`` if given, else :meth:`metrics` with ``thresholds``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"csv": self.to_csv(out / "timeseries.csv")}
        if parquet:
            paths["parquet"] = self.to_parquet(out / "timeseries.parquet")
        paths["metrics"] = out / "metrics.json"
        m = self.metrics(**thresholds) if metrics is None else plain(metrics)
        paths["metrics"].write_text(json.dumps(_json_safe(m), indent=2, sort_keys=True))
        return paths

    # ------------------------------------------------------------------ metrics
    def step_duration(self) -> float:
        """dt if given, else the median time increment (0 with fewer than two rows)."""
        if self.dt is not None:
            return float(self.dt)
        t = np.array([r["t"] for r in self._rows])
        return float(np.median(np.diff(t))) if t.size > 1 else 0.0

    def metrics(self, *, danger_distance: float | None = None, emergency_distance: float | None = None,
                danger_key: str | None = None, danger_level: float | None = None,
                emergency_level: float | None = None) -> dict[str, Any]:
        """Summary numbers (see the module docstring)."""
        a = self.arrays()
        n = len(self)
        dt = self.step_duration()
        t = a.get("t", np.zeros(0))
        m: dict[str, Any] = {"steps": n, "dt": dt, "duration": n * dt}
        dcols = [k for k in self._columns if k.startswith("d_") and k not in self._info_keys]
        if dcols and n:
            D = np.stack([a[k] for k in dcols], axis=1)
            dmin_row = np.nanmin(np.where(np.isnan(D), np.inf, D), axis=1)
            i = int(np.argmin(dmin_row))
            j = int(np.argmin(np.where(np.isnan(D[i]), np.inf, D[i])))
            m.update(min_distance=float(dmin_row[i]), min_distance_time=float(t[i]),
                     min_distance_object=dcols[j][2:])
        else:
            dmin_row = np.full(n, np.inf)
            m.update(min_distance=math.inf, min_distance_time=None, min_distance_object=None)
        ccols = [k for k in self._columns if k.startswith("contact_") and k not in self._info_keys]
        touching = dmin_row <= 0.0
        for k in ccols:
            touching = touching | (np.nan_to_num(a[k]) > 0.5)
        m["collision"] = bool(np.any(touching))
        m["first_contact_time"] = float(t[np.argmax(touching)]) if m["collision"] else None
        if danger_distance is not None:
            m["time_in_danger_distance"] = float(np.count_nonzero(dmin_row < danger_distance) * dt)
        if emergency_distance is not None:
            m["time_in_emergency_distance"] = float(np.count_nonzero(dmin_row < emergency_distance) * dt)
        if danger_key is not None:
            if danger_key not in a:
                raise KeyError(f"danger_key={danger_key!r}: no such column (columns: {self.columns})")
            v = a[danger_key]
            if danger_level is not None:
                m["time_in_danger"] = float(np.count_nonzero(v >= danger_level) * dt)
            if emergency_level is not None:
                m["time_in_emergency"] = float(np.count_nonzero(v >= emergency_level) * dt)
        DQ = self.matrix("dq")
        if DQ.size:
            flat = int(np.nanargmax(np.abs(DQ)))
            m["max_joint_speed"] = float(np.abs(DQ).flat[flat])
            m["max_joint_speed_joint"] = flat % DQ.shape[1]
        ct = a.get("control_time")
        if ct is not None and np.any(np.isfinite(ct)):
            ct = ct[np.isfinite(ct)]
            m.update(control_time_mean=float(np.mean(ct)), control_time_p99=float(np.percentile(ct, 99)),
                     control_time_max=float(np.max(ct)))
        return m


def _json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def plain(x: Any) -> Any:
    """``x`` as plain YAML/JSON data: numpy arrays and numbers to lists and Python numbers,
    non-finite floats to None, mapping keys to str."""
    if isinstance(x, dict):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return plain(x.tolist())
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, (np.floating, float)):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    return x


def write_json(path: str | os.PathLike, data: Any) -> Path:
    """``data`` (see :func:`plain`) as indented JSON, keys in their order."""
    path = Path(path)
    path.write_text(json.dumps(plain(data), indent=2))
    return path
