"""Figures of an experiment, for every kind: :func:`plot_experiment` writes them (``result.out`` set).

- ``safety``: one PNG per entry of ``plots``, every controller on the same axes as in the
  thesis's figures (:func:`safety_figure` builds one, :func:`plot_safety` writes them all);
- ``cartesian``, ``tracking``, ``admittance``: ``<kind>.png``, panels over time from the run's
  recorder (:func:`task_figure`, :func:`plot_task`); ``ik`` has no figure.

Reading them at a glance:

- one colour per controller in every figure of a run: its ``color`` key, else :data:`PALETTE` by
  the controller's position (:func:`controller_colors`); curves that coincide stay visible, the
  earlier controllers drawn wider underneath the later ones (:func:`line_widths`);
- reference levels are grey (or the controller's colour when controllers differ) horizontal
  lines labelled at the right edge, the labels moved apart so that none overlaps another: V_r's
  danger and emergency levels, μ's threshold (ω2 starts below it) and target √λ_tar, λ1's target
  λ_tar, h's threshold, the distance plot's contact line (0) and each controller's danger distance;
- a quantity that spans more than :data:`LOG_DECADES` decades is drawn on a log scale (V_r,
  which reaches 1e11 when an object hits a control point; the errors of the task figures); the
  control-step histogram has log-spaced bins on a log axis;
- h_r and h_p are clipped at :data:`CLIP_H` above the threshold (a danger field explodes at
  contact) and say so; ``mode`` has one row per controller (no step hides another); ``omega`` one
  row for ω1 and one for ω2; ``distance`` a second row with the distance the controllers act on
  (nearest control point to the object's surface) and their danger distances, where they have one.

Every ``*_figure`` function returns a :class:`matplotlib.figure.Figure` (no pyplot state), so
tests can read its axes, lines, labels and scales; reference lines carry a ``gid``
(``"threshold:<name>"``, ``"contact"``, ``"danger:<name>"``, ``"target"``, ``"clip"``).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

CLIP_H = 3.0  # h - threshold above this is drawn at this value (a danger field explodes at contact)
LOG_DECADES = 2.0  # a positive quantity whose max/min exceeds 10**LOG_DECADES gets a log axis
PALETTE = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink",
           "tab:gray", "tab:olive", "tab:cyan")
REF_COLOR = "0.35"  # reference lines shared by every controller
DPI = 110
#: potentials whose target is λ1 = λ_tar along u_tar (μ = √λ_tar); the others maximise μ or det A
TARGET_POTENTIALS = ("psd_distance", "vector_norm", "frobenius_norm")
SAFETY_KINDS = ("mu", "mu_vs_distance", "lambda1", "V_r", "distance", "omega", "path", "joints", "h_r", "h_p",
                "mode", "control_time")


# ---------------------------------------------------------------------------- shared helpers
def controller_colors(specs: Sequence[Any]) -> dict[str, str]:
    """label -> colour of each controller entry: its ``color`` key, else :data:`PALETTE` by position."""
    return {c.label: (c.color or PALETTE[i % len(PALETTE)]) for i, c in enumerate(specs)}


def line_widths(n: int) -> list[float]:
    """Widths for n overlaid curves, the first widest: coinciding curves show as nested stripes."""
    if n <= 1:
        return [1.8] * n
    return [1.2 + 1.4 * (n - 1 - i) / (n - 1) for i in range(n)]


def spans_decades(values: Iterable[np.ndarray], decades: float = LOG_DECADES, zeros: bool = False) -> bool:
    """True if the finite positive values span more than ``decades`` decades and none is
    negative; a zero also rules the log axis out unless ``zeros`` (errors that are exactly 0 at
    some samples: those are left out of a log axis)."""
    finite = [np.asarray(v, float)[np.isfinite(v)] for v in values]
    allv = np.concatenate(finite) if finite else np.zeros(0)
    if allv.size == 0 or np.any(allv < 0) or (not zeros and np.any(allv == 0)):
        return False
    allv = allv[allv > 0]
    if allv.size == 0:
        return False
    return bool(np.log10(allv.max() / allv.min()) > decades)


def _new_figure(rows: int = 1, height: float = 4.2, width: float = 7.6, sharex: bool = True) -> tuple[Figure, Any]:
    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=sharex, squeeze=False)[:, 0]
    return fig, axes


def reference_lines(ax: Axes, refs: Sequence[tuple[float, str, str, str, str]], fontsize: float = 7.5) -> None:
    """Horizontal reference lines (value, label, colour, linestyle, gid), each labelled at the right
    edge of ``ax``; labels closer than one text line are pushed apart (none overlaps another).
    Call after the data are drawn and the scale is set."""
    refs = [r for r in refs if r[0] is not None and np.isfinite(r[0])]
    if not refs:
        return
    for value, _, color, ls, gid in refs:
        line = ax.axhline(value, color=color, ls=ls, lw=1.0, zorder=1)
        line.set_gid(gid)
    ax.relim()
    ax.autoscale_view()
    lo, hi = ax.get_ylim()
    log = ax.get_yscale() == "log"

    def frac(v: float) -> float:
        if log:
            return float((np.log10(v) - np.log10(lo)) / (np.log10(hi) - np.log10(lo)))
        return float((v - lo) / (hi - lo))

    fig = ax.figure
    size = fig.get_size_inches() if isinstance(fig, Figure) else (0.0, 4.0)
    height_in = size[1] * ax.get_position().height
    gap = 1.25 * fontsize / 72.0 / max(height_in, 0.5)  # one text line, in axes fraction
    placed = sorted(((frac(v), label, color) for v, label, color, _, _ in refs), key=lambda x: x[0])
    ys = [p[0] for p in placed]
    for i in range(1, len(ys)):  # push up what is too close to the one below
        ys[i] = max(ys[i], ys[i - 1] + gap)
    overflow = ys[-1] - 1.0
    if overflow > 0:  # then shift the stack down, keeping the gaps
        ys = [y - overflow for y in ys]
        for i in range(len(ys) - 2, -1, -1):
            ys[i] = min(ys[i], ys[i + 1] - gap)
    for y, (_, label, color) in zip(ys, placed):
        ax.text(1.01, y, label, transform=ax.transAxes, va="center", ha="left", fontsize=fontsize, color=color,
                clip_on=False)


def _legend(fig: Figure, ax: Axes, n: int) -> None:
    if n == 0:
        return
    if n <= 4:
        ax.legend(fontsize=8, loc="best")
    else:
        handles, labels = ax.get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncols=2 if n <= 8 else 3, fontsize=8, frameon=False)


def _focus_index(spec, focus: str) -> int:
    names = [p.name for p in spec.control_points]
    return names.index(focus) if focus in names else len(names) - 1


def _resolved(result) -> dict[str, dict]:
    return {e.get("label"): e for e in (result.resolved or {}).get("controllers_resolved", [])}


def _at_point(values, index: int) -> float | None:
    if values is None:
        return None
    a = np.atleast_1d(np.asarray(values, float))
    if a.size == 0:
        return None
    return float(a[index] if a.size > index else a[0])


def _shared(refs: list[tuple[str, float | None]], colors: dict[str, str], fmt: str, name: str, ls: str, gid: str,
            unit: str = "") -> list:
    """One reference line per distinct value of ``refs`` ((controller label, value) pairs), labelled
    ``name value unit``: in the colour of its controller when only one of several has it, else grey."""
    given = [(label, float(v)) for label, v in refs if v is not None and np.isfinite(v)]
    out = []
    for v in sorted({round(w, 12) for _, w in given}):
        owners = [label for label, w in given if round(w, 12) == v]
        color = colors[owners[0]] if len(owners) == 1 and len(colors) > 1 else REF_COLOR
        out.append((v, f"{name} {format(v, fmt)}{unit}", color, ls, gid))
    return out


def _object_radius(o) -> float:
    if o.shape == "sphere":
        return float(o.radius)
    size = o.size if o.size is not None else (2 * o.radius,) * 3
    return float(np.linalg.norm(size) / 2.0)


def danger_distances(c) -> list[tuple[str, float]]:
    """The danger distances of a controller entry, measured from a control point to an object's
    surface (what the controllers act on): hierarchical 1/v_danger - r and 1/v_emergency - r are
    returned as ("danger", 1/v) and ("emergency", 1/v) (the caller subtracts the radius); the
    velocity damper's d_i (influence) and d_s (stop); the distance CBF's d_safe. [] for the others."""
    if c.type == "hierarchical":
        return [("danger", 1.0 / c.v_danger), ("emergency", 1.0 / c.v_emergency)]
    if c.type == "velocity_damper":
        return [("influence d_i", c.velocity_damper.d_i), ("stop d_s", c.velocity_damper.d_s)]
    if c.type == "distance_cbf":
        return [("d_safe", c.distance_cbf.d_safe)]
    return []


def _point_object_distance(a: dict, points: list[str], objects: list) -> np.ndarray | None:
    """min over control points and objects of ‖x_c - x_o‖ - r_o, per row (None without positions)."""
    best = None
    for p in points:
        if f"cp_{p}_x" not in a:
            return None
        xc = np.stack([a[f"cp_{p}_{ax}"] for ax in "xyz"], axis=1)
        for o in objects:
            if f"o_{o.name}_x" not in a:
                return None
            xo = np.stack([a[f"o_{o.name}_{ax}"] for ax in "xyz"], axis=1)
            d = np.linalg.norm(xc - xo, axis=1) - _object_radius(o)
            best = d if best is None else np.fmin(best, d)
    return best


# ---------------------------------------------------------------------------- safety figures
def safety_figure(result, kind: str) -> Figure | None:
    """The figure ``kind`` (an entry of ``plots``) of a safety result, or None if no controller
    recorded what it shows (e.g. ``V_r`` of invariance controllers)."""
    if kind not in SAFETY_KINDS:
        raise ValueError(f"unknown plot {kind!r} (one of {', '.join(SAFETY_KINDS)})")
    spec = result.spec
    specs = {c.label: c for c in spec.controller_specs()}
    colors = controller_colors(list(specs.values()))
    runs = [(label, rec, rec.arrays()) for label, rec in result.recorders.items()]
    widths = dict(zip([r[0] for r in runs], line_widths(len(runs))))
    focus = spec.focus_point or spec.control_points[-1].name
    ctx = _Context(result, spec, specs, colors, runs, widths, focus)
    fig = _BUILDERS[kind](ctx)
    return fig


class _Context:
    """What every safety figure builder reads."""

    def __init__(self, result, spec, specs, colors, runs, widths, focus):
        self.result, self.spec, self.specs, self.colors = result, spec, specs, colors
        self.runs, self.widths, self.focus = runs, widths, focus
        self.resolved = _resolved(result)
        self.focus_index = _focus_index(spec, focus)

    def style(self, label: str, **kw) -> dict:
        """Line style of a controller: its colour, its width, later controllers on top."""
        order = [r[0] for r in self.runs].index(label)
        return dict(label=label, color=self.colors[label], lw=self.widths[label], zorder=2 + order, **kw)

    def title(self, ax: Axes, text: str) -> None:
        """``experiment: text`` above the first axes."""
        ax.set_title(f"{self.spec.name}: {text}", fontsize=10)

    def lam_tar(self, label: str) -> float | None:
        """λ_tar of a controller at the focus point, if its potential has a target."""
        c = self.specs[label]
        if c.type not in ("hierarchical", "preparatory") or c.potential not in TARGET_POTENTIALS:
            return None
        return _at_point(self.resolved.get(label, {}).get("lam_tar_resolved"), self.focus_index)

    def mu_threshold(self, label: str) -> float | None:
        """μ threshold of a hierarchical controller with a preparatory potential (ω2 > 0 below it)."""
        c = self.specs[label]
        if c.type != "hierarchical" or c.potential is None:
            return None
        return _at_point(self.resolved.get(label, {}).get("mu_threshold_resolved"), self.focus_index)


def _finish(fig: Figure, ctx: _Context, ax: Axes, n: int) -> Figure:
    for a in fig.axes:
        a.grid(alpha=0.3)
    _legend(fig, ax, n)
    return fig


def _mu_refs(ctx: _Context, sqrt: bool) -> list:
    labels = [r[0] for r in ctx.runs]
    refs = []
    if sqrt:
        refs += _shared([(lb, ctx.mu_threshold(lb)) for lb in labels], ctx.colors, ".3g", "threshold", "--",
                        "threshold:mu")
    targets = [(lb, ctx.lam_tar(lb)) for lb in labels]
    if sqrt:
        targets = [(lb, None if v is None else float(np.sqrt(v))) for lb, v in targets]
    refs += _shared(targets, ctx.colors, ".3g", "target √λ_tar" if sqrt else "target λ_tar", "-.", "target")
    return refs


def _fig_mu(ctx: _Context, against_distance: bool = False) -> Figure | None:
    key = f"mu_{ctx.focus}"
    runs = [r for r in ctx.runs if key in r[2]]
    if not runs:
        return None
    fig, (ax,) = _new_figure()
    for label, rec, a in runs:
        x = _joint_distance(rec) if against_distance else a["t"]
        ax.plot(x, a[key], **ctx.style(label))
    ax.set_xlabel("joint-space distance travelled [rad]" if against_distance else "time [s]")
    ax.set_ylabel(f"directional manipulability μ at {ctx.focus}")
    reference_lines(ax, _mu_refs(ctx, sqrt=True))
    ctx.title(ax, "μ over the joint path" if against_distance else "directional manipulability μ = √(u_tarᵀ A u_tar)")
    return _finish(fig, ctx, ax, len(runs))


def _fig_lambda1(ctx: _Context) -> Figure | None:
    key = f"lambda1_{ctx.focus}"
    runs = [r for r in ctx.runs if key in r[2]]
    if not runs:
        return None
    fig, (ax,) = _new_figure()
    for label, _, a in runs:
        ax.plot(a["t"], a[key], **ctx.style(label))
    ax.set(xlabel="time [s]", ylabel=f"largest eigenvalue λ1 of A at {ctx.focus}")
    reference_lines(ax, _mu_refs(ctx, sqrt=False))
    ctx.title(ax, "λ1, the largest eigenvalue of A")
    return _finish(fig, ctx, ax, len(runs))


def _fig_V_r(ctx: _Context) -> Figure | None:
    """V_r at the focus point; spanning decades: a log axis, and below it a linear zoom on the
    thresholds (up to twice the emergency level) where the controllers differ."""
    key = f"V_r_{ctx.focus}"
    runs = [r for r in ctx.runs if key in r[2]]
    if not runs:
        return None
    log = spans_decades([a[key] for _, _, a in runs])
    fig, axes = _new_figure(rows=2 if log else 1, height=6.6 if log else 4.2)
    hier = [lb for lb, _, _ in runs if ctx.specs[lb].type == "hierarchical"]
    refs = _shared([(lb, ctx.specs[lb].v_danger) for lb in hier], ctx.colors, ".3g", "danger", ":",
                   "threshold:danger")
    refs += _shared([(lb, ctx.specs[lb].v_emergency) for lb in hier], ctx.colors, ".3g", "emergency", "--",
                    "threshold:emergency")
    unit = f"V_r at {ctx.focus} [1/m]"
    for i, ax in enumerate(axes):
        for label, _, a in runs:
            ax.plot(a["t"], a[key], **ctx.style(label))
        if i == 0 and log:
            ax.set_yscale("log")
            ax.set_ylabel(unit + " (log)")
        elif log:  # the zoom
            top = 2.0 * max([r[0] for r in refs] or [float(np.nanmin([np.nanmax(a[key]) for _, _, a in runs]))])
            ax.set_ylim(0.0, top)
            ax.set_ylabel(f"zoom: V_r ≤ {top:.3g} [1/m]")
        else:
            ax.set_ylabel(unit)
        reference_lines(ax, refs)  # (keeps a limit set by hand: the zoom)
    axes[-1].set_xlabel("time [s]")
    ctx.title(axes[0], "repulsive potential V_r = 1/‖x_c − x_o‖")
    return _finish(fig, ctx, axes[0], len(runs))


def _fig_distance(ctx: _Context) -> Figure | None:
    objects = list(ctx.spec.objects)
    runs = [r for r in ctx.runs if any(k.startswith("d_") and np.any(np.isfinite(r[2][k])) for k in r[2])]
    if not runs:
        return None
    points = [p.name for p in ctx.spec.control_points]
    point_d = {label: _point_object_distance(a, points, objects) for label, _, a in runs} if objects else {}
    dangers = {label: danger_distances(ctx.specs[label]) for label, _, _ in runs}
    second = any(point_d.get(lb) is not None and dangers[lb] for lb, _, _ in runs)
    fig, axes = _new_figure(rows=2 if second else 1, height=6.4 if second else 4.2)
    ax = axes[0]
    styles = ("-", "--", ":", "-.")
    for label, _, a in runs:
        dcols = [k for k in a if k.startswith("d_") and np.any(np.isfinite(a[k]))]
        for j, k in enumerate(dcols):
            style = ctx.style(label, ls=styles[j % len(styles)])
            if len(dcols) > 1:
                style["label"] = f"{label} ({k[2:]})"
            ax.plot(a["t"], np.where(np.isfinite(a[k]), a[k], np.nan), **style)
    ax.set_ylabel("link–object distance [m]\n(closest points, PyBullet)")
    reference_lines(ax, [(0.0, "contact", "tab:red", "-", "contact")])
    ctx.title(ax, "distance")
    if second:
        ax2 = axes[1]
        radius = min(_object_radius(o) for o in objects)
        refs: list = []
        for label, _, a in runs:
            d = point_d.get(label)
            if d is None or not dangers[label]:
                continue
            ax2.plot(a["t"], d, **ctx.style(label))
        by_name: dict[str, list] = {}
        for label, _, _ in runs:
            if point_d.get(label) is None:
                continue
            for name, value in dangers[label]:
                if ctx.specs[label].type == "hierarchical":
                    value = value - radius  # 1/v is a centre distance: to the object's surface
                by_name.setdefault(name, []).append((label, value))
        for name, vals in by_name.items():
            refs += _shared(vals, ctx.colors, ".3g", name, ":" if "emergency" not in name else "--",
                            f"danger:{name}", unit=" m")
        refs.append((0.0, "at the surface", "tab:red", "-", "contact"))
        ax2.set_ylabel("nearest control point to\nthe object's surface [m]")
        reference_lines(ax2, refs)
    axes[-1].set_xlabel("time [s]")
    return _finish(fig, ctx, ax, len(runs))


def _fig_omega(ctx: _Context) -> Figure | None:
    runs = [r for r in ctx.runs if "omega1" in r[2]]
    if not runs:
        return None
    fig, (ax1, ax2) = _new_figure(rows=2, height=5.6)
    for label, _, a in runs:
        ax1.plot(a["t"], a["omega1"], **ctx.style(label))
        ax2.plot(a["t"], a["omega2"], **ctx.style(label))
    ax1.set_ylabel("ω1: weight of avoidance\nover the nominal task")
    ax2.set_ylabel("ω2: weight of preparatory\nover repulsive")
    ax2.set_xlabel("time [s]")
    for ax in (ax1, ax2):
        ax.set_ylim(-0.05, 1.05)
    ctx.title(ax1, "blending weights ω1, ω2 (4.4.50)-(4.4.57)")
    return _finish(fig, ctx, ax1, len(runs))


def _fig_path(ctx: _Context) -> Figure | None:
    key = f"cp_{ctx.focus}_x"
    runs = [r for r in ctx.runs if key in r[2]]
    if not runs:
        return None
    fig, (ax,) = _new_figure(height=5.0, width=6.4)
    for label, _, a in runs:
        x, y = a[f"cp_{ctx.focus}_x"], a[f"cp_{ctx.focus}_y"]
        line, = ax.plot(x, y, **ctx.style(label))
        ax.plot(x[-1:], y[-1:], marker="o", ms=5, color=line.get_color(), ls="none")
    first = runs[0][2]
    ax.plot(first[f"cp_{ctx.focus}_x"][:1], first[f"cp_{ctx.focus}_y"][:1], marker="s", ms=6, color="k", ls="none",
            label="start")
    ax.set(xlabel="x [m]", ylabel="y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ctx.title(ax, f"path of {ctx.focus} (● end)")
    return _finish(fig, ctx, ax, len(runs) + 1)


def _fig_joints(ctx: _Context) -> Figure | None:
    mats = [(label, rec.matrix("q"), a["t"]) for label, rec, a in ctx.runs]
    n = max((Q.shape[1] for _, Q, _ in mats), default=0)
    if n == 0:
        return None
    fig, axes = _new_figure(rows=n, height=1.5 * n + 1.0)
    for label, Q, t in mats:
        for i in range(Q.shape[1]):
            axes[i].plot(t, Q[:, i], **ctx.style(label))
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"q{i + 1} [rad]")
    axes[-1].set_xlabel("time [s]")
    ctx.title(axes[0], "joint angles")
    return _finish(fig, ctx, axes[0], len(mats))


def _fig_h(ctx: _Context, which: str) -> Figure | None:
    key = f"y_{which}"
    runs = [r for r in ctx.runs if key in r[2] and np.any(np.isfinite(r[2][key]))]
    if not runs:
        return None
    fig, (ax,) = _new_figure()
    clipped = False
    for label, _, a in runs:
        y = a[key]
        clipped = clipped or bool(np.nanmax(y) > CLIP_H)
        ax.plot(a["t"], np.minimum(y, CLIP_H), **ctx.style(label))
    name = "repulsive h_r" if which == "r" else "preparatory h_p"
    note = f"\n(clipped at {CLIP_H:g})" if clipped else ""
    ax.set(xlabel="time [s]", ylabel=f"h_{which} − threshold, max over rows{note}")
    refs = [(0.0, "threshold", REF_COLOR, "--", "threshold:h")]
    if clipped:
        refs.append((CLIP_H, f"clipped at {CLIP_H:g}", REF_COLOR, ":", "clip"))
    reference_lines(ax, refs)
    ctx.title(ax, f"{name} − threshold (≤ 0: safe)")
    return _finish(fig, ctx, ax, len(runs))


def _fig_mode(ctx: _Context) -> Figure | None:
    from invariance.control.invariance_control import Mode

    runs = [r for r in ctx.runs if "mode" in r[2]]
    if not runs:
        return None
    names = {m.code: m.value.replace("_", " ") for m in Mode}
    used = sorted({0} | {int(v) for _, _, a in runs for v in np.unique(a["mode"][np.isfinite(a["mode"])])})
    level = {code: i for i, code in enumerate(used)}  # the modes visited, one tick each, in code order
    fig, axes = _new_figure(rows=len(runs), height=0.9 + (0.45 * len(used) + 0.35) * len(runs))
    for ax, (label, _, a) in zip(axes, runs):
        y = np.array([level.get(int(v), np.nan) if np.isfinite(v) else np.nan for v in a["mode"]])
        style = ctx.style(label)
        style["lw"] = 1.8
        ax.step(a["t"], y, where="post", **style)
        ax.fill_between(a["t"], 0, y, step="post", color=ctx.colors[label], alpha=0.15, lw=0)
        ax.set_yticks(range(len(used)), [names.get(c, str(c)) for c in used], fontsize=8)
        ax.set_ylim(-0.3, len(used) - 0.7)
        ax.set_title(label, loc="left", fontsize=9, color=ctx.colors[label])
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{ctx.spec.name}: mode of the invariance controller", fontsize=10)
    return fig


def _fig_control_time(ctx: _Context) -> Figure | None:
    runs = [r for r in ctx.runs if "control_time" in r[2] and np.any(np.isfinite(r[2]["control_time"]))]
    if not runs:
        return None
    fig, (ax,) = _new_figure()
    us = {label: 1e6 * a["control_time"][np.isfinite(a["control_time"]) & (a["control_time"] > 0)]
          for label, _, a in runs}
    allv = np.concatenate(list(us.values()))
    lo, hi = float(allv.min()), float(allv.max())
    bins = np.geomspace(lo, hi * 1.0001, 60) if hi > lo else np.array([lo * 0.9, lo * 1.1])
    for label, _, _ in runs:
        v = us[label]
        style = ctx.style(label)
        style["label"] = f"{label} (median {np.median(v):.0f} µs)"
        ax.hist(v, bins=bins, histtype="step", **style)
        ax.axvline(float(np.median(v)), color=ctx.colors[label], ls="--", lw=1.0, gid="median")
    ax.set_xscale("log")
    ax.set(xlabel="control step [µs] (log, log-spaced bins)", ylabel="steps")
    ctx.title(ax, "control-step time")
    return _finish(fig, ctx, ax, len(runs))


_BUILDERS = {
    "mu": _fig_mu,
    "mu_vs_distance": lambda ctx: _fig_mu(ctx, against_distance=True),
    "lambda1": _fig_lambda1,
    "V_r": _fig_V_r,
    "distance": _fig_distance,
    "omega": _fig_omega,
    "path": _fig_path,
    "joints": _fig_joints,
    "h_r": lambda ctx: _fig_h(ctx, "r"),
    "h_p": lambda ctx: _fig_h(ctx, "p"),
    "mode": _fig_mode,
    "control_time": _fig_control_time,
}


def _joint_distance(rec) -> np.ndarray:
    Q = rec.matrix("q")
    if len(Q) < 2:
        return np.zeros(len(Q))
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])


def plot_experiment(result) -> list[Path]:
    """The figures of ``result`` (an :class:`~sim.experiment.ExperimentResult`) in ``result.out``."""
    if result.out is None:
        raise ValueError("the result has no output directory: save it first (ExperimentResult.save)")
    return plot_safety(result) if result.spec.kind == "safety" else plot_task(result)


def plot_safety(result) -> list[Path]:
    """``<kind>.png`` in ``result.out`` for each entry of ``plots`` that has data; returns the files."""
    written = []
    for kind in result.spec.plots:
        fig = safety_figure(result, kind)
        if fig is None:
            continue
        path = Path(result.out) / f"{kind}.png"
        fig.savefig(path, dpi=DPI)
        written.append(path)
    return written


# ---------------------------------------------------------------- motion and joint-control tasks
AXIS_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink")


def _panels(rows) -> Figure:
    """rows: (title, t, {label: (y, style)}, ylabel, error); one panel each, over t; an ``error``
    panel (values >= 0) gets a log axis where it spans decades."""
    fig, axes = _new_figure(rows=len(rows), height=2.4 * len(rows) + 0.6)
    for ax, (title, x, ys, ylabel, error) in zip(axes, rows):
        for label, (y, style) in ys.items():
            ax.plot(x, y, label=label, **style)
        if error and spans_decades([y for y, _ in ys.values()], zeros=True):
            ax.set_yscale("log", nonpositive="mask")  # exact zeros are left out
            ylabel += " (log)"
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if len(ys) > 1:
            ax.legend(fontsize=7, ncols=min(3, len(ys)))
    axes[-1].set_xlabel("time [s]")
    return fig


def _joint_lines(M: np.ndarray, name: str, **style) -> dict:
    return {f"{name}{i + 1}": (M[:, i], dict(color=AXIS_COLORS[i % len(AXIS_COLORS)], lw=1.2, **style))
            for i in range(M.shape[1])}


def _cartesian_rows(a: dict, rec, metrics: dict) -> list:
    return [("tool position error along the path", a["t"], {"‖Δp‖": (a["position_error"], dict(color="tab:blue"))},
             "position error [m]", True),
            ("tool orientation error along the path", a["t"],
             {"angle": (a["orientation_error"], dict(color="tab:orange"))}, "orientation error [rad]", True),
            ("joint angles", a["t"], _joint_lines(rec.matrix("q"), "q"), "q [rad]", False)]


def _tracking_rows(a: dict, rec, metrics: dict) -> list:
    E = rec.matrix("q_ref") - rec.matrix("q")
    return [("joint tracking error q_ref − q", a["t"], _joint_lines(E, "e"), "error [rad]", False),
            ("tool position error", a["t"], {"‖Δp‖": (a["tool_error"], dict(color="tab:blue"))}, "error [m]", True)]


def _admittance_rows(a: dict, rec, metrics: dict) -> list:
    D, F, t = rec.matrix("displacement"), rec.matrix("force"), a["t"]
    expected = metrics["expected_displacement_m"]
    disp = {}
    for i, ax in enumerate("xyz"):
        disp[ax] = (D[:, i], dict(color=AXIS_COLORS[i], lw=1.4))
        disp[f"{ax}: K⁻¹f"] = (np.full(t.size, expected[i]), dict(color=AXIS_COLORS[i], lw=1.0, ls="--"))
    return [("tool displacement (solid) and its steady state K⁻¹f (dashed)", t, disp, "displacement [m]", False),
            ("measured force", t, {ax: (F[:, i], dict(color=AXIS_COLORS[i])) for i, ax in enumerate("xyz")},
             "force [N]", False)]


TASK_FIGURES = {"cartesian": _cartesian_rows, "tracking": _tracking_rows, "admittance": _admittance_rows}


def task_figure(result) -> Figure | None:
    """The figure of a task run (None for kinds without one: ``ik``)."""
    rows_of = TASK_FIGURES.get(result.spec.kind)
    if rows_of is None:
        return None
    (label, rec), = result.recorders.items()
    fig = _panels(rows_of(rec.arrays(), rec, result.metrics[label]))
    fig.suptitle(f"{result.spec.name} ({result.spec.kind})", fontsize=10)
    return fig


def plot_task(result) -> list[Path]:
    """``<kind>.png`` of a task run in ``result.out`` (nothing for kinds without a figure)."""
    fig = task_figure(result)
    if fig is None:
        return []
    path = Path(result.out) / f"{result.spec.kind}.png"
    fig.savefig(path, dpi=DPI)
    return [path]
