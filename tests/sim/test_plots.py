"""Every plot kind renders with the axes, labels, scales and reference lines it should have.

The figures are built from synthetic time series (no simulation) on the shipped experiments'
specs, and read back from the matplotlib Figure objects: lines and their colours, axis labels,
y/x scales, reference lines (found by their gid), the right-edge labels (never overlapping).
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from sim.experiment import Experiment
from sim.experiment_result import ExperimentResult
from sim.plots import (
    CLIP_H,
    PALETTE,
    controller_colors,
    plot_experiment,
    safety_figure,
    spans_decades,
    task_figure,
)
from sim.recorder import Recorder
from sim.regression import compare
from sim.regression import figure as regression_figure

T = np.linspace(0.0, 1.0, 201)


def _result(name: str, series: dict, overrides=None, resolved: dict | None = None) -> ExperimentResult:
    spec = Experiment.load(name, overrides).spec
    recorders = {label: Recorder.from_series({"t": T, **s}) for label, s in series.items()}
    P = len(spec.control_points)
    entries = [{"label": c.label, "lam_tar_resolved": [0.25] * P, "mu_threshold_resolved": [c.mu_threshold] * P}
               for c in spec.controller_specs()]
    for e in entries:
        e.update((resolved or {}).get(e["label"], {}))
    return ExperimentResult(spec, None, {label: {} for label in series}, recorders,
                            {"controllers_resolved": entries})


def _labels(name: str) -> list[str]:
    return [c.label for c in Experiment.load(name).spec.controller_specs()]


def _data_lines(ax):
    return [ln for ln in ax.get_lines() if ln.get_gid() is None]


def _refs(ax, gid_prefix: str):
    return [ln for ln in ax.get_lines() if (ln.get_gid() or "").startswith(gid_prefix)]


def _edge_labels(fig):
    """Right-edge labels of the reference lines: texts in axes coordinates beyond x = 1."""
    return [t for ax in fig.axes for t in ax.texts if t.get_position()[0] > 1.0]


def _assert_no_overlap(fig):
    FigureCanvasAgg(fig).draw()
    boxes = [t.get_window_extent() for t in _edge_labels(fig)]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (_edge_labels(fig)[i].get_text(), _edge_labels(fig)[j].get_text())


def _vr_series(labels, spike: float | None):
    out = {}
    for i, label in enumerate(labels):
        v = 1.5 + 2.0 * T + 0.2 * i
        if spike is not None and i == 3:
            v = v.copy()
            v[120] = spike
        out[label] = {"V_r_cp5": v, "mu_cp5": 0.1 + 0.3 * T, "lambda1_cp5": 0.02 + 0.2 * T,
                      "omega1": np.clip(T - 0.3, 0, 1), "omega2": np.clip(1 - T, 0, 1), "d_ball": 0.4 - 0.5 * T,
                      "cp_cp5_x": 0.6 - 0.2 * T, "cp_cp5_y": 0.0 * T, "cp_cp5_z": 0.5 + 0 * T,
                      "cp_cp2_x": 0.0 * T, "cp_cp2_y": 0.0 * T, "cp_cp2_z": 0.3 + 0 * T,
                      "cp_cp3_x": 0.2 + 0 * T, "cp_cp3_y": 0.0 * T, "cp_cp3_z": 0.4 + 0 * T,
                      "o_ball_x": 1.2 - 0.5 * T, "o_ball_y": 0 * T, "o_ball_z": 0.5 + 0 * T,
                      "q": np.stack([np.sin(T + k) for k in range(6)], axis=1),
                      "control_time": 1e-4 * (1 + np.arange(T.size) % 7) * (1 + i)}
    return out


# ---------------------------------------------------------------------------- colours
def test_colours_are_the_color_key_else_the_palette_by_position():
    specs = [SimpleNamespace(label="a", color=None), SimpleNamespace(label="b", color="tab:pink"),
             SimpleNamespace(label="c", color=None)]
    assert controller_colors(specs) == {"a": PALETTE[0], "b": "tab:pink", "c": PALETTE[2]}


def test_one_colour_per_controller_across_every_figure_of_a_run():
    name = "indy7_singular_approach"
    labels = _labels(name)
    res = _result(name, _vr_series(labels, None), overrides={f"controllers.{i}.color": None for i in range(2)})
    seen: dict[str, set] = {label: set() for label in labels}
    for kind in ("mu", "V_r", "distance", "omega"):
        fig = safety_figure(res, kind)
        for ax in fig.axes:
            for line in _data_lines(ax):
                if line.get_label() in seen:
                    seen[line.get_label()].add(line.get_color())
    assert seen == {labels[0]: {PALETTE[0]}, labels[1]: {PALETTE[1]}}


# ---------------------------------------------------------------------------- V_r
def test_V_r_spike_gets_a_log_axis_a_linear_zoom_and_labelled_thresholds_that_do_not_overlap():
    name = "indy7_approach_all_potentials"
    labels = _labels(name)
    res = _result(name, _vr_series(labels, spike=1.5e11))
    fig = safety_figure(res, "V_r")
    full, zoom = fig.axes[:2]
    assert full.get_yscale() == "log" and zoom.get_yscale() == "linear"
    spec = res.spec.controller_specs()[0]
    assert zoom.get_ylim() == (0.0, 2 * spec.v_emergency)  # the thresholds and what happens around them
    assert "[1/m]" in full.get_ylabel() and "[1/m]" in zoom.get_ylabel() and zoom.get_xlabel() == "time [s]"
    for ax in (full, zoom):
        assert [ln.get_label() for ln in _data_lines(ax)] == labels
        assert [ln.get_color() for ln in _data_lines(ax)] == [c.color for c in res.spec.controller_specs()]
        danger, emergency = _refs(ax, "threshold:danger"), _refs(ax, "threshold:emergency")
        assert len(danger) == 1 and danger[0].get_ydata()[0] == spec.v_danger
        assert len(emergency) == 1 and emergency[0].get_ydata()[0] == spec.v_emergency
        texts = sorted(t.get_text() for t in ax.texts)
        assert texts == [f"danger {spec.v_danger:g}", f"emergency {spec.v_emergency:g}"]
    _assert_no_overlap(fig)


def test_V_r_without_a_spike_stays_linear():
    name = "indy7_singular_approach"
    fig = safety_figure(_result(name, _vr_series(_labels(name), None)), "V_r")
    assert len(fig.axes) == 1 and fig.axes[0].get_yscale() == "linear" and fig.axes[0].get_xlabel() == "time [s]"


def test_close_thresholds_are_labelled_apart():
    name = "indy7_singular_approach"
    res = _result(name, _vr_series(_labels(name), None), overrides={"controller_defaults.v_danger": 2.5,
                                                                   "controller_defaults.v_emergency": 2.52})
    _assert_no_overlap(safety_figure(res, "V_r"))


def test_spans_decades():
    assert spans_decades([np.array([1.0, 2.0]), np.array([1e3])])
    assert not spans_decades([np.array([1.0, 50.0])])
    assert not spans_decades([np.array([0.0, 1e6])])  # a zero: no log axis


# ---------------------------------------------------------------------------- distance
def test_distance_has_a_contact_line_and_the_controllers_danger_distances():
    name = "indy7_baselines"
    labels = _labels(name)
    res = _result(name, _vr_series(labels, None))
    fig = safety_figure(res, "distance")
    top, bottom = fig.axes[:2]
    assert "[m]" in top.get_ylabel() and "[m]" in bottom.get_ylabel() and bottom.get_xlabel() == "time [s]"
    assert [ln.get_ydata()[0] for ln in _refs(top, "contact")] == [0.0]
    assert [ln.get_ydata()[0] for ln in _refs(bottom, "contact")] == [0.0]
    dangers = {ln.get_gid(): ln.get_ydata()[0] for ln in _refs(bottom, "danger:")}
    c = {s.label: s for s in res.spec.controller_specs()}
    r = res.spec.objects[0].radius
    assert dangers["danger:danger"] == pytest.approx(1 / c["repulsive only"].v_danger - r)
    assert dangers["danger:emergency"] == pytest.approx(1 / c["repulsive only"].v_emergency - r)
    assert dangers["danger:influence d_i"] == c["velocity damper"].velocity_damper.d_i
    assert dangers["danger:stop d_s"] == c["velocity damper"].velocity_damper.d_s
    assert dangers["danger:d_safe"] == c["distance CBF"].distance_cbf.d_safe
    # the bottom panel is the control point's distance to the ball's surface
    d = _data_lines(bottom)[0].get_ydata()
    np.testing.assert_allclose(d[0], 1.2 - 0.6 - r)
    _assert_no_overlap(fig)


def test_distance_without_danger_distances_is_one_panel_with_the_contact_line():
    name = "indy7_invariance_safe"
    labels = _labels(name)
    series = {label: {"d_ball": 0.3 - 0.2 * T, "y_r": -1 + T, "y_p": -0.5 + 0 * T} for label in labels}
    fig = safety_figure(_result(name, series), "distance")
    assert len(fig.axes) == 1 and len(_refs(fig.axes[0], "contact")) == 1
    assert len(_data_lines(fig.axes[0])) == len(labels)


# ---------------------------------------------------------------------------- μ, λ1
def test_mu_has_threshold_and_target():
    name = "indy7_singular_approach"
    labels = _labels(name)
    res = _result(name, _vr_series(labels, None))
    fig = safety_figure(res, "mu")
    ax = fig.axes[0]
    assert "μ" in ax.get_ylabel() and ax.get_xlabel() == "time [s]"
    psd = next(c for c in res.spec.controller_specs() if c.potential == "psd_distance")
    assert [ln.get_ydata()[0] for ln in _refs(ax, "threshold:mu")] == [psd.mu_threshold]
    assert [ln.get_ydata()[0] for ln in _refs(ax, "target")] == [pytest.approx(0.5)]  # √0.25
    assert any("target" in t.get_text() for t in _edge_labels(fig))
    fig = safety_figure(res, "mu_vs_distance")
    assert fig.axes[0].get_xlabel().startswith("joint-space distance") and _refs(fig.axes[0], "target")


def test_lambda1_has_the_target_lam_tar():
    name = "planar2_singular"
    labels = _labels(name)
    series = {label: {"lambda1_ee": 1 + 5 * T, "mu_ee": np.sqrt(5 * T), "q": np.stack([T, -T], axis=1),
                      "cp_ee_x": np.cos(T), "cp_ee_y": np.sin(T), "cp_ee_z": 0 * T} for label in labels}
    res = _result(name, series, resolved={label: {"lam_tar_resolved": [6.0]} for label in labels})
    ax = safety_figure(res, "lambda1").axes[0]
    assert [ln.get_ydata()[0] for ln in _refs(ax, "target")] == [6.0]
    ax = safety_figure(res, "mu").axes[0]
    assert not _refs(ax, "threshold:mu")  # preparatory controllers have no ω2 threshold
    assert [ln.get_ydata()[0] for ln in _refs(ax, "target")] == [pytest.approx(np.sqrt(6.0))]
    ax = safety_figure(res, "path").axes[0]
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    assert {ln.get_label() for ln in ax.get_lines()} >= set(labels) | {"start"}


# ---------------------------------------------------------------------------- ω, joints
def test_omega_has_one_row_per_weight():
    name = "indy7_singular_approach"
    labels = _labels(name)
    fig = safety_figure(_result(name, _vr_series(labels, None)), "omega")
    ax1, ax2 = fig.axes
    assert ax1.get_ylabel().startswith("ω1") and ax2.get_ylabel().startswith("ω2")
    assert [ln.get_label() for ln in _data_lines(ax1)] == labels == [ln.get_label() for ln in _data_lines(ax2)]
    assert ax1.get_ylim() == (-0.05, 1.05)


def test_joints_one_row_per_joint():
    name = "indy7_singular_approach"
    fig = safety_figure(_result(name, _vr_series(_labels(name), None)), "joints")
    assert len(fig.axes) == 6 and fig.axes[2].get_ylabel() == "q3 [rad]"
    assert all(len(_data_lines(ax)) == 2 for ax in fig.axes)


def test_overlaid_curves_stay_visible_earlier_ones_wider():
    name = "indy7_invariance_solvers"
    labels = _labels(name)
    same = {"d_ball": 0.3 - 0.2 * T, "y_r": -1 + T, "y_p": -0.5 + 0 * T, "control_time": 1e-4 + 0 * T}
    ax = safety_figure(_result(name, {label: same for label in labels}), "h_r").axes[0]
    widths = [ln.get_linewidth() for ln in _data_lines(ax)]
    assert widths == sorted(widths, reverse=True) and widths[0] > widths[-1]


# ---------------------------------------------------------------------------- h_r, h_p
def test_h_r_keeps_its_clipped_note_when_only_an_earlier_controller_is_clipped():
    name = "indy7_invariance_dangerous"
    first, last = _labels(name)
    series = {first: {"y_r": np.where(T > 0.5, 1e6, -1.0), "y_p": 0 * T - 0.3},
              last: {"y_r": -1 + 0.5 * T, "y_p": np.full(T.size, np.nan)}}
    fig = safety_figure(_result(name, series), "h_r")
    ax = fig.axes[0]
    assert f"(clipped at {CLIP_H:g})" in ax.get_ylabel()
    assert max(_data_lines(ax)[0].get_ydata()) == CLIP_H
    assert [ln.get_ydata()[0] for ln in _refs(ax, "threshold:h")] == [0.0]
    assert [ln.get_ydata()[0] for ln in _refs(ax, "clip")] == [CLIP_H]
    _assert_no_overlap(fig)
    # h_p: the repulsive-only controller has no preparatory rows (NaN): only the other is drawn
    ax = safety_figure(_result(name, series), "h_p").axes[0]
    assert [ln.get_label() for ln in _data_lines(ax)] == [first] and "clipped" not in ax.get_ylabel()


# ---------------------------------------------------------------------------- mode
def test_mode_has_one_row_per_controller_with_the_modes_visited():
    name = "indy7_invariance_dangerous"
    first, last = _labels(name)
    series = {first: {"mode": np.where(T < 0.5, 0.0, 1.0)}, last: {"mode": np.where(T < 0.3, 0.0, 2.0)}}
    fig = safety_figure(_result(name, series), "mode")
    assert len(fig.axes) == 2
    for ax, label in zip(fig.axes, (first, last)):
        assert ax.get_title(loc="left") == label and [ln.get_label() for ln in _data_lines(ax)] == [label]
        assert [t.get_text() for t in ax.get_yticklabels()] == ["nominal", "corrective", "dangerous initial"]
    np.testing.assert_array_equal(np.unique(_data_lines(fig.axes[1])[0].get_ydata()), [0, 2])  # tick positions
    assert fig.axes[-1].get_xlabel() == "time [s]"


# ---------------------------------------------------------------------------- control time
def test_control_time_histogram_has_log_bins_on_a_log_axis():
    name = "indy7_invariance_solvers"
    labels = _labels(name)
    rng = np.random.default_rng(0)
    series = {label: {"control_time": 1e-4 * np.exp(rng.normal(0, 0.3, T.size)) * (1 + 10 * (T > 0.99)) * (i + 1)}
              for i, label in enumerate(labels)}
    fig = safety_figure(_result(name, series), "control_time")
    ax = fig.axes[0]
    assert ax.get_xscale() == "log" and "[µs]" in ax.get_xlabel()
    edges = np.unique(np.round(ax.patches[0].get_xy()[:, 0], 9))
    ratios = edges[1:] / edges[:-1]
    np.testing.assert_allclose(ratios, ratios[0], rtol=1e-6)  # log-spaced bins
    assert len(ax.patches) == len(labels)
    medians = [ln for ln in ax.get_lines() if ln.get_gid() == "median"]
    assert len(medians) == len(labels)


def test_unknown_kind_and_missing_data():
    name = "indy7_invariance_safe"
    res = _result(name, {label: {"d_ball": 0.3 + 0 * T} for label in _labels(name)})
    assert safety_figure(res, "V_r") is None  # invariance controllers record no V_r
    with pytest.raises(ValueError, match="unknown plot"):
        safety_figure(res, "nonsense")


# ---------------------------------------------------------------------------- tasks
def _task_result(name: str, series: dict, metrics: dict) -> ExperimentResult:
    spec = Experiment.load(name).spec
    return ExperimentResult(spec, None, {spec.kind: metrics}, {spec.kind: Recorder.from_series({"t": T, **series})}, {})


def test_cartesian_figure_has_separate_units_and_a_log_axis_for_tiny_errors():
    fig = task_figure(_task_result("fig3_7_cartesian", {
        "position_error": 1e-12 + 1e-9 * T, "orientation_error": 8e-11 * (1 + np.sin(30 * T) ** 2) + 1e-14,
        "q": np.stack([T] * 7, axis=1)}, {}))
    pos, ori, joints = fig.axes
    assert pos.get_ylabel().startswith("position error [m]") and ori.get_ylabel().startswith("orientation error [rad]")
    assert pos.get_yscale() == "log" and joints.get_yscale() == "linear" and joints.get_xlabel() == "time [s]"
    assert len(joints.get_lines()) == 7


def test_tracking_and_admittance_figures():
    fig = task_figure(_task_result("pid_tracking", {"q": np.stack([T, T], 1), "q_ref": np.stack([T + 1e-3, T], 1),
                                                    "tool_error": 1e-3 + 0 * T}, {}))
    assert [ax.get_ylabel() for ax in fig.axes] == ["error [rad]", "error [m]"]  # 1 mm everywhere: linear
    fig = task_figure(_task_result("admittance", {"displacement": np.stack([T, T, T], 1) * 0.01,
                                                  "force": np.stack([T, T, T], 1)},
                                   {"expected_displacement_m": [0.02, -0.01, 0.016]}))
    disp, force = fig.axes
    assert disp.get_ylabel() == "displacement [m]" and force.get_ylabel() == "force [N]"
    dashed = [ln for ln in disp.get_lines() if ln.get_linestyle() == "--"]
    assert [ln.get_ydata()[0] for ln in dashed] == [0.02, -0.01, 0.016]
    assert task_figure(_task_result("ik_accuracy", {"x": T}, {})) is None


# ---------------------------------------------------------------------------- regression
def test_regression_figure_has_units_full_labels_and_red_drift():
    baseline = {"exp_a": {"controller one": {"min_distance": 0.1, "time_in_emergency": 0.0, "max_V_r_max": 3.0,
                                             "joint_path_length": 1.0}},
                "exp_b": {"controller two": {"min_distance": -0.05, "time_in_emergency": 0.5, "max_V_r_max": 2.0,
                                             "joint_path_length": 0.5}}}
    current = {"exp_a": {"controller one": dict(baseline["exp_a"]["controller one"], min_distance=0.2)},
               "exp_b": {"controller two": dict(baseline["exp_b"]["controller two"], max_V_r_max=1.5e11)}}
    fig = regression_figure(compare(current, baseline))
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["minimum distance [m]", "time in emergency [s]", "maximum V_r [1/m]", "joint path length [rad]"]
    FigureCanvasAgg(fig).draw()
    ticks = [t.get_text() for t in fig.axes[0].get_yticklabels()]
    assert ticks == ["exp_a / controller one", "exp_b / controller two"]
    assert all(t.get_rotation() == 0 and t.get_fontsize() >= 8 for t in fig.axes[0].get_yticklabels())
    assert fig.axes[2].get_xscale() == "log" and fig.axes[0].get_xscale() == "linear"
    red = [p for p in fig.axes[0].patches if p.get_facecolor()[:3] == pytest.approx((0.839, 0.153, 0.157), abs=1e-2)]
    assert len(red) == 1  # the drifted min_distance of exp_a


def test_plot_experiment_writes_each_requested_png(tmp_path):
    name = "indy7_singular_approach"
    res = _result(name, _vr_series(_labels(name), None))
    res.out = tmp_path
    written = plot_experiment(res)
    assert [p.name for p in written] == [f"{k}.png" for k in res.spec.plots]
    assert all(p.stat().st_size > 10_000 for p in written)
