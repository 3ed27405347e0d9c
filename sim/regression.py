"""Regression runs: the shipped experiments against a stored baseline, with plots that show drift.

``invariance regress`` runs each experiment (optionally shortened), collects a few behaviour
metrics per controller (minimum distance, collision, time in emergency, maximum V_r, joint-space
path length), compares them with ``regression/baseline.json`` of the configuration directories (the
shipped ``configs/regression/baseline.json`` unless a ``--configs`` / ``INVARIANCE_CONFIGS``
directory has its own) and writes

    DIR/regression.json   current, baseline and relative change of every metric
    DIR/regression.png    one panel per metric: baseline vs current, per experiment and controller

A metric drifts when |current - baseline| > rtol·|baseline| + atol; the command exits 1 then.
``--update-baseline`` writes the current numbers as the new baseline (commit it deliberately): into
the first user configuration directory if there is one, else into the shipped file.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Callable

from modules.config_paths import ConfigNotFoundError, find_config, shipped_configs, user_config_dirs

BASELINE_FILE = "baseline.json"
METRICS = ("min_distance", "time_in_emergency", "max_V_r_max", "joint_path_length")
DEFAULT_EXPERIMENTS = ("indy7_singular_approach", "planar2_singular", "planar2_nonsingular",
                       "modman6_regular_approach", "indy7_invariance_dangerous")


def baseline_file(for_writing: bool = False) -> Path:
    """The baseline that is compared against (a user directory's wins over the shipped one); with
    `for_writing`, where ``--update-baseline`` writes: the first user directory, else the shipped file."""
    if for_writing:
        users = user_config_dirs()
        return (users[0] if users else shipped_configs()) / "regression" / BASELINE_FILE
    try:
        return find_config("regression", BASELINE_FILE)
    except ConfigNotFoundError:
        return shipped_configs() / "regression" / BASELINE_FILE


def collect(experiments, out: Path, overrides: list[str], progress: Callable[[str], None] | None = None,
            step_progress: Callable[[str, int, int, float], None] | None = None) -> dict:
    """Run each experiment (with ``overrides``) into ``out``; the regression metrics per controller.
    ``progress(name)`` is called as each experiment starts, ``step_progress`` is each run's
    ``progress`` (:meth:`sim.Experiment.run`)."""
    from .experiment import Experiment

    current: dict = {}
    loaded = {name: Experiment.load(name, overrides) for name in experiments}  # every name and --set checked first
    out.mkdir(parents=True, exist_ok=True)
    for name, exp in loaded.items():
        if progress:
            progress(name)
        result = exp.run(out / name, progress=step_progress)
        current[name] = {label: {k: _num(m.get(k)) for k in METRICS + ("collision",)}
                         for label, m in result.metrics.items()}
    return current


def _num(x):
    if isinstance(x, bool):
        return x
    if x is None:
        return None
    return float(x) if math.isfinite(float(x)) else None


def compare(current: dict, baseline: dict, rtol: float = 0.05, atol: float = 1e-3) -> list[dict]:
    """One row per metric: baseline, current, change and whether it drifted (module docstring)."""
    rows = []
    for exp, ctrls in current.items():
        for label, metrics in ctrls.items():
            for key, value in metrics.items():
                base = baseline.get(exp, {}).get(label, {}).get(key)
                if base is None or value is None or isinstance(value, bool):
                    drift = (base is not None and value != base)
                    change = None
                else:
                    change = value - base
                    drift = abs(change) > rtol * abs(base) + atol
                rows.append({"experiment": exp, "controller": label, "metric": key, "baseline": base,
                             "current": value, "change": change, "drift": bool(drift),
                             "new": base is None and value is not None})
    return rows


#: the unit and a readable name of each regression metric (the axis titles of regression.png)
METRIC_LABELS = {"min_distance": "minimum distance [m]", "time_in_emergency": "time in emergency [s]",
                 "max_V_r_max": "maximum V_r [1/m]", "joint_path_length": "joint path length [rad]"}


def figure(rows: list[dict]):
    """The figure of regression.png (a :class:`matplotlib.figure.Figure`): one column per metric
    (its unit in the title), one row per experiment / controller named in full on the left,
    baseline (grey) and current (blue; red where it drifted) bars side by side; a log axis where a
    metric spans more than two decades (V_r reaches 1e11 at contact)."""
    import numpy as np
    from matplotlib.figure import Figure

    from .plots import spans_decades

    keys = [k for k in METRICS if any(r["metric"] == k for r in rows)]
    cases = list(dict.fromkeys((r["experiment"], r["controller"]) for r in rows if r["metric"] in keys))
    fig = Figure(figsize=(3.0 * max(len(keys), 1) + 4.0, 0.32 * len(cases) + 1.6), layout="constrained")
    axes = fig.subplots(1, max(len(keys), 1), sharey=True, squeeze=False)[0]
    y = np.arange(len(cases))
    for ax, key in zip(axes, keys):
        by_case = {(r["experiment"], r["controller"]): r for r in rows if r["metric"] == key}
        sel = [by_case.get(c) for c in cases]
        base = np.array([np.nan if r is None or r["baseline"] is None else float(r["baseline"]) for r in sel])
        cur = np.array([np.nan if r is None or r["current"] is None else float(r["current"]) for r in sel])
        colors = ["tab:red" if r is not None and r["drift"] else "tab:blue" for r in sel]
        if spans_decades([base, cur]):
            ax.set_xscale("log")
        ax.barh(y - 0.2, base, 0.4, label="baseline", color="lightgray", edgecolor="gray")
        ax.barh(y + 0.2, cur, 0.4, label="current", color=colors)
        if np.nanmin(np.concatenate([base, cur, [0.0]])) < 0:
            ax.axvline(0.0, color="0.3", lw=0.8)
        for yi, (b, c) in enumerate(zip(base, cur)):
            if np.isnan(b) and np.isnan(c):
                ax.text(0.02, yi, "n/a", transform=ax.get_yaxis_transform(), va="center", fontsize=7, color="0.4")
        ax.set_title(METRIC_LABELS.get(key, key), fontsize=9)
        ax.grid(axis="x", alpha=0.3)
        ax.tick_params(axis="x", labelsize=8)
    axes[0].set_yticks(y, [f"{e} / {c}" for e, c in cases], fontsize=8)
    axes[0].invert_yaxis()
    axes[0].legend(fontsize=8, loc="lower right")
    fig.suptitle("regression: baseline (grey) vs current (blue; red = drift)", fontsize=10)
    return fig


def plot(rows: list[dict], path: Path) -> Path:
    """regression.png at ``path`` (:func:`figure`)."""
    figure(rows).savefig(path, dpi=100)
    return path


def run_regression(out: Path, experiments=DEFAULT_EXPERIMENTS, overrides=None, update_baseline=False,
                   baseline_path: Path | None = None, progress=None, rtol: float = 0.05,
                   step_progress=None) -> tuple[list[dict], Path]:
    """Run, compare with the baseline (`baseline_path`, default :func:`baseline_file`) and plot;
    `update_baseline` writes the merged baseline (to `baseline_path`, default the writing target)."""
    from .run_output import output_lock

    read_path = baseline_path if baseline_path is not None else baseline_file()
    write_path = baseline_path if baseline_path is not None else baseline_file(for_writing=True)
    with output_lock(out):  # one regression into `out` at a time; each experiment's folder is atomic
        current = collect(experiments, out, overrides or [], progress, step_progress)
        baseline = json.loads(read_path.read_text()) if read_path.exists() else {}
        rows = compare(current, baseline, rtol=rtol)
        _write_atomic(out / "regression.json", json.dumps({"current": current, "baseline": baseline, "rows": rows},
                                                          indent=2))
        png = plot(rows, out / "regression.png")
        if update_baseline:
            write_path.parent.mkdir(parents=True, exist_ok=True)
            merged = {**baseline, **current}
            _write_atomic(write_path, json.dumps(merged, indent=2, sort_keys=True) + "\n")
    return rows, png


def _write_atomic(path: Path, text: str) -> None:
    """``text`` into ``path`` through a temporary file beside it: never a half-written file."""
    import os

    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)
