"""The report of a sweep: ``DIR/summary.json``, ``DIR/summary.md``, the plots, and ``--compare``.

Which scenarios count: a scenario with an error row (any controller) is counted apart
(``errors``), and so is one whose measured initial distance is below
``report.min_initial_distance`` (``too_close``: it started touching, or nearly); the others are
*evaluated*, by every controller on the same set. An evaluated scenario is *avoidable* when at
least one controller kept its distance above 0 (no collision), *unavoidable* when none did.

Per controller: the collision rate over the evaluated scenarios with its 95 % Wilson score
interval (:func:`wilson`), the same over the avoidable ones, and quantiles of the minimum distance;
per slice (robot × approach kind × speed band) the collision rate and interval of each controller.
Plots (:mod:`sim.sweep_plots`): ``heatmap_<controller>.png`` and ``min_distance_cdf.png``.

:func:`compare` (``invariance sweep --compare BASELINE``) pairs the scenarios evaluated in both
summaries: per controller, the scenarios whose outcome flipped, and whether the collision rate
changed significantly (exact McNemar test on the flips, two-sided p < 0.05). A significant change
is drift (the command exits 1); flips alone are listed, not drift (a scenario right at a threshold
may flip between machines).
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .experiment_files import slug
from .sweep_config import APPROACH_KINDS, Sweep

Z95 = 1.959963984540054  # the two-sided 95 % quantile of the standard normal
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
SUMMARY_JSON, SUMMARY_MD = "summary.json", "summary.md"


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion successes/n (nan, nan for n = 0):
    (p + z²/2n ± z √(p(1-p)/n + z²/4n²)) / (1 + z²/n)."""
    if n <= 0:
        return math.nan, math.nan
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def _rate(collisions: int, n: int) -> dict:
    lo, hi = wilson(collisions, n)
    return {"n": n, "collisions": collisions, "rate": collisions / n if n else None,
            "ci95": [lo, hi] if n else None}


def _quantiles(values: list[float]) -> dict:
    a = np.asarray([v for v in values if v is not None], float)
    if not a.size:
        return {}
    return {f"q{int(100 * q)}": float(np.quantile(a, q)) for q in QUANTILES}  # inf (out of range) sorts last


def summarize(sweep: Sweep, rows: list[dict]) -> dict:
    """The summary of a sweep's rows (module docstring), as plain JSON data."""
    spec = sweep.spec
    labels = spec.labels()
    by_k: dict[int, dict[str, dict]] = {}
    for r in rows:
        by_k.setdefault(int(r["scenario"]), {})[r["controller"]] = r
    errors, too_close, evaluated = [], [], []
    for k in sorted(by_k):
        got = by_k[k]
        if any(got.get(label, {}).get("error") or label not in got for label in labels):
            errors.append(k)
            continue
        initial = min((float(got[label]["initial_distance"]) for label in labels
                       if got[label].get("initial_distance") is not None), default=math.inf)
        if initial < spec.report.min_initial_distance:
            too_close.append(k)
            continue
        evaluated.append(k)
    avoidable = [k for k in evaluated if any(not by_k[k][label]["collision"] for label in labels)]
    avoidable_set = set(avoidable)
    controllers = {}
    for label in labels:
        hits = [k for k in evaluated if by_k[k][label]["collision"]]
        entry = _rate(len(hits), len(evaluated))
        entry["avoidable"] = _rate(len([k for k in hits if k in avoidable_set]), len(avoidable))
        entry["min_distance"] = _quantiles([by_k[k][label]["min_distance"] for k in evaluated])
        entry["errors"] = sum(1 for k in by_k if by_k[k].get(label, {}).get("error"))
        controllers[label] = entry
    slices: dict[tuple, list[int]] = {}
    for k in evaluated:
        r = by_k[k][labels[0]]
        slices.setdefault((r["robot"], r["approach"], r["speed_band"]), []).append(k)
    band_order = {b: i for i, b in enumerate(spec.speed_bands())}
    kind_order = {a: i for i, a in enumerate(APPROACH_KINDS)}
    slice_rows = []
    for key in sorted(slices, key=lambda t: (t[0], kind_order.get(t[1], 99), band_order.get(t[2], 99))):
        ks = slices[key]
        slice_rows.append({"robot": key[0], "approach": key[1], "speed_band": key[2], "n": len(ks),
                           "controllers": {label: _rate(sum(bool(by_k[k][label]["collision"]) for k in ks), len(ks))
                                           for label in labels}})
    grid = {}
    for label in labels:
        cells = {}
        for band in spec.speed_bands():
            for kind in APPROACH_KINDS:
                ks = [k for k in evaluated
                      if by_k[k][label]["speed_band"] == band and by_k[k][label]["approach"] == kind]
                if ks:
                    cells[f"{band}|{kind}"] = _rate(sum(bool(by_k[k][label]["collision"]) for k in ks), len(ks))
        grid[label] = cells
    wall = [float(r["wall_time"]) for r in rows if r.get("wall_time") is not None]
    sim_time = sum(by_k[k][labels[0]].get("duration") or 0.0 for k in by_k if labels[0] in by_k[k]) * len(labels)
    return {
        "sweep": spec.name, "sha256": sweep.sha256, "controllers_order": labels,
        "scenarios": {"run": len(by_k), "of": spec.scenarios, "errors": len(errors), "too_close": len(too_close),
                      "evaluated": len(evaluated), "avoidable": len(avoidable),
                      "unavoidable": len(evaluated) - len(avoidable)},
        "min_initial_distance": spec.report.min_initial_distance,
        "controllers": controllers, "slices": slice_rows, "speed_band_x_approach": grid,
        "wall_time_total": float(sum(wall)), "simulated_time_total": float(sim_time),
        "error_scenarios": errors, "too_close_scenarios": too_close,
        "outcomes": {str(k): [int(bool(by_k[k][label]["collision"])) for label in labels] for k in evaluated},
    }


def _pct(x) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f} %"


def _ci(ci) -> str:
    return "-" if not ci else f"[{100 * ci[0]:.1f}, {100 * ci[1]:.1f}] %"


def _m(x) -> str:
    return "-" if x is None else ("inf" if math.isinf(x) else f"{x:.3f}")


def markdown(summary: dict) -> str:
    """summary.md: the counts, the table per controller, the slices."""
    s, labels = summary["scenarios"], summary["controllers_order"]
    lines = [f"# Sweep `{summary['sweep']}`", "",
             f"{s['run']} of {s['of']} scenarios run: {s['errors']} with an error and {s['too_close']} starting "
             f"within {100 * summary['min_initial_distance']:g} cm of the arm are counted apart; {s['evaluated']} "
             f"evaluated, of which {s['avoidable']} avoidable (some controller kept a distance > 0) and "
             f"{s['unavoidable']} that no controller survived.", "",
             "| controller | collisions | rate | 95 % CI (Wilson) | on avoidable | 95 % CI | min distance q5 / q50 / "
             "q95 [m] | error rows |", "|---|---|---|---|---|---|---|---|"]
    for label in labels:
        c = summary["controllers"][label]
        q = c["min_distance"]
        lines.append(f"| {label} | {c['collisions']} / {c['n']} | {_pct(c['rate'])} | {_ci(c['ci95'])} | "
                     f"{_pct(c['avoidable']['rate'])} | {_ci(c['avoidable']['ci95'])} | "
                     f"{_m(q.get('q5'))} / {_m(q.get('q50'))} / {_m(q.get('q95'))} | {c['errors']} |")
    lines += ["", "## Collision rate per slice (robot × approach × speed band [m/s])", "",
              "| robot | approach | speed | n | " + " | ".join(labels) + " |",
              "|---|---|---|---|" + "---|" * len(labels)]
    for sl in summary["slices"]:
        cells = " | ".join(_pct(sl["controllers"][label]["rate"]) for label in labels)
        lines.append(f"| {sl['robot']} | {sl['approach']} | {sl['speed_band']} | {sl['n']} | {cells} |")
    lines += ["", f"Wall time of the simulations: {summary['wall_time_total']:.0f} s for "
              f"{summary['simulated_time_total']:.0f} simulated seconds.", ""]
    return "\n".join(lines)


def write_report(sweep: Sweep, rows: list[dict], out: str | Path, plots: bool = True) -> tuple[dict, list[Path]]:
    """summary.json, summary.md and (with ``plots``) the PNG files in ``out``; the summary and the files."""
    import os

    out = Path(out)
    summary = summarize(sweep, rows)
    files = []
    for name, text in ((SUMMARY_JSON, json.dumps(_finite(summary), indent=1) + "\n"), (SUMMARY_MD, markdown(summary))):
        tmp = out / f".{name}.tmp-{os.getpid()}"
        tmp.write_text(text)
        os.replace(tmp, out / name)
        files.append(out / name)
    if plots and summary["scenarios"]["evaluated"]:
        from .sweep_plots import plot_cdf, plot_heatmap

        for label in summary["controllers_order"]:
            files.append(plot_heatmap(summary, label, sweep.spec.speed_bands(), out / f"heatmap_{slug(label)}.png"))
        files.append(plot_cdf(sweep, rows, summary, out / "min_distance_cdf.png"))
    return summary, files


def _finite(x: Any) -> Any:
    """JSON cannot hold inf: a distance beyond the measured range is written as the string "inf"."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    return x


def load_summary(path: str | Path) -> dict:
    """A summary.json, or the one in a sweep's output folder."""
    p = Path(path)
    if p.is_dir():
        p = p / SUMMARY_JSON
    if not p.is_file():
        from .sweep_run import SweepError

        raise SweepError(f"--compare {path}: no {SUMMARY_JSON} there")
    return json.loads(p.read_text())


def compare(current: dict, baseline: dict, alpha: float = 0.05) -> dict:
    """Drift of ``current`` against ``baseline`` (module docstring): per controller in both, the
    paired scenarios, the flips and the McNemar p-value; ``drift`` lists the significant ones."""
    from scipy.stats import binomtest

    cur_o, base_o = current.get("outcomes", {}), baseline.get("outcomes", {})
    cur_l, base_l = current["controllers_order"], baseline["controllers_order"]
    common = sorted(set(cur_o) & set(base_o), key=int)
    out: dict[str, Any] = {"paired_scenarios": len(common), "controllers": {}, "drift": []}
    for label in [x for x in cur_l if x in base_l]:
        i, j = cur_l.index(label), base_l.index(label)
        flips = [{"scenario": int(k), "baseline": bool(base_o[k][j]), "current": bool(cur_o[k][i])}
                 for k in common if bool(cur_o[k][i]) != bool(base_o[k][j])]
        worse = sum(f["current"] for f in flips)
        better = len(flips) - worse
        p = binomtest(min(worse, better), len(flips), 0.5).pvalue if flips else 1.0
        n = len(common)
        entry = {"baseline_rate": (sum(base_o[k][j] for k in common) / n) if n else None,
                 "current_rate": (sum(cur_o[k][i] for k in common) / n) if n else None,
                 "flips": flips, "newly_colliding": worse, "newly_avoiding": better, "p_value": float(p),
                 "significant": bool(p < alpha)}
        out["controllers"][label] = entry
        if entry["significant"]:
            out["drift"].append(label)
    return out
