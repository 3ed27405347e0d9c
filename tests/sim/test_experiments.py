"""The thesis's claims of section 4.5 on short runs of the shipped experiments (not pictures)."""
import json

import numpy as np
import pytest

from invariance.measures.control_points import ControlPoint
from modules import assemble
from modules.config_paths import find_config, list_configs, shipped_configs
from modules.yaml_lines import load_plain
from sim.experiment import run_experiment
from sim.experiment_config import ExperimentConfigError, load_experiment
from sim.runner import _build_objects, _q0

EXP = shipped_configs() / "experiments"


def experiment_file(name: str):
    """The experiment file of that name (through the configuration lookup, as ``invariance run NAME``)."""
    return find_config("experiments", name)


def _series(result, label, key):
    return result.recorders[label].arrays()[key]


def _joint_distance(result, label):
    Q = result.recorders[label].matrix("q")
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])


@pytest.fixture(scope="module")
def singular(tmp_path_factory):
    return run_experiment(experiment_file("planar2_singular"), tmp_path_factory.mktemp("p2s"),
                          ["duration=0.6"], plots=False)


def test_singular_2dof_psd_vector_directional_escape_at_once_squared_and_frobenius_stay_flat(singular):
    t = _series(singular, "PSD distance (k = 1)", "t")
    early = np.searchsorted(t, 0.05)
    for label in ("PSD distance (k = 1)", "vector norm", "directional manipulability"):
        mu = _series(singular, label, "mu_ee")
        assert mu[0] < 1e-6  # the start is exactly singular along u_tar
        assert mu[early] > 0.2, label  # μ rises from the first steps
    for label in ("Frobenius norm", "squared directional manipulability"):
        mu = _series(singular, label, "mu_ee")
        assert np.max(mu) < 1e-6, label  # zero gradient at the singularity: no motion for the whole run


def _run_controllers(name, out, overrides, labels):
    """``run_experiment`` of the shipped experiment ``name`` with only the controllers ``labels``
    (the controllers of an experiment are independent runs: each one's series are unchanged)."""
    spec, _ = load_experiment(EXP / f"{name}.yaml", overrides)
    spec = spec.model_copy(update={"controllers": [c for c in spec.controllers if c["label"] in labels]})
    assert sorted(c["label"] for c in spec.controllers) == sorted(labels)
    return run_experiment(spec, out, plots=False)


@pytest.fixture(scope="module")
def nonsingular(tmp_path_factory):
    return run_experiment(experiment_file("planar2_nonsingular"), tmp_path_factory.mktemp("p2n"),
                          ["duration=4.0"], plots=False)


@pytest.fixture(scope="module")
def nonsingular_coarse(tmp_path_factory):
    """The same 4 s run at dt = 4 ms, only the three controllers the claims compare. The
    controllers are gradient flows q̇ = -k_p ∂V_p/∂q: their λ1, alignment and joint path lengths
    at 4 ms agree with the 1 ms run to about 1e-3."""
    return _run_controllers("planar2_nonsingular", tmp_path_factory.mktemp("p2n_coarse"),
                            ["duration=4.0", "dt=0.004"],
                            ["PSD distance (k = 1)", "PSD distance (k = 0)", "vector norm"])


@pytest.mark.slow
def test_nonsingular_2dof_psd_reaches_target_and_travels_less_than_vector_norm(nonsingular):
    check_nonsingular(nonsingular)


def test_nonsingular_2dof_psd_reaches_target_and_travels_less_than_vector_norm_at_4ms(nonsingular_coarse):
    check_nonsingular(nonsingular_coarse)


def check_nonsingular(nonsingular):
    lam_tar = 4.0
    lam1 = _series(nonsingular, "PSD distance (k = 1)", "lambda1_ee")
    align = _series(nonsingular, "PSD distance (k = 1)", "alignment_ee")
    assert lam1[-1] == pytest.approx(lam_tar, rel=0.03)  # λ1 -> λ_tar
    assert align[-1] > 0.999  # u1 -> ±u_tar
    # PSD distance with k = 0 ignores λ_tar: it aligns the axis but stops short of λ_tar
    assert _series(nonsingular, "PSD distance (k = 0)", "lambda1_ee")[-1] < 0.5 * lam_tar
    target_mu = np.sqrt(lam_tar)

    def distance_to_converge(label):
        mu = _series(nonsingular, label, "mu_ee")
        k = int(np.argmax(np.abs(mu - target_mu) < 0.05 * target_mu))
        assert abs(mu[k] - target_mu) < 0.05 * target_mu, f"{label} did not converge"
        return _joint_distance(nonsingular, label)[k]

    assert distance_to_converge("PSD distance (k = 1)") < distance_to_converge("vector norm")


@pytest.fixture(scope="module")
def approach(tmp_path_factory):
    out = tmp_path_factory.mktemp("i7")
    return run_experiment(experiment_file("indy7_singular_approach"), out, [], plots=True)


@pytest.fixture(scope="module")
def approach_coarse(tmp_path_factory):
    """The approach at dt = 4 ms, until 2.2 s (the repulsive-only arm's μ at cp5 passes 0.1 at
    about 2.09 s; minimum distances and that time agree with the 1 ms run to about 1e-3)."""
    return run_experiment(EXP / "indy7_singular_approach.yaml", tmp_path_factory.mktemp("i7_coarse"),
                          ["dt=0.004", "duration=2.2"], plots=False)


@pytest.fixture(scope="module")
def approach_short(tmp_path_factory):
    """The first 0.3 s of the approach, with plots: what a run writes."""
    return run_experiment(EXP / "indy7_singular_approach.yaml", tmp_path_factory.mktemp("i7_short"),
                          ["duration=0.3"], plots=True)


@pytest.mark.slow
def test_indy7_approach_psd_keeps_larger_distance_and_never_reaches_emergency(approach):
    check_approach(approach)


def test_indy7_approach_psd_keeps_larger_distance_and_never_reaches_emergency_at_4ms(approach_coarse):
    check_approach(approach_coarse)


def check_approach(approach):
    m = approach.metrics
    rep, psd = m["repulsive only"], m["repulsive + PSD"]
    assert psd["min_distance"] > rep["min_distance"] + 0.05
    assert psd["collision"] is False
    assert psd["time_in_emergency"] == 0.0
    assert rep["time_in_emergency"] > 0.0  # the baseline does reach it: the comparison is not vacuous
    # the preparatory action raises μ at cp5 long before the repulsive-only arm reacts
    t = _series(approach, "repulsive + PSD", "t")
    k_psd = np.argmax(_series(approach, "repulsive + PSD", "mu_cp5") > 0.1)
    k_rep = np.argmax(_series(approach, "repulsive only", "mu_cp5") > 0.1)
    assert t[k_psd] + 0.5 < t[k_rep]


@pytest.mark.slow
def test_run_writes_metrics_timeseries_plots_and_resolved_config(approach):
    check_run_outputs(approach)


def test_short_run_writes_metrics_timeseries_plots_and_resolved_config(approach_short):
    check_run_outputs(approach_short)


def check_run_outputs(approach):
    out = approach.out
    data = json.loads((out / "metrics.json").read_text())
    assert set(data) == {"repulsive only", "repulsive + PSD"}
    for slug in ("repulsive_only", "repulsive_psd"):
        assert (out / slug / "timeseries.csv").exists() and (out / slug / "metrics.json").exists()
    for plot in ("mu", "V_r", "distance", "omega"):
        assert (out / f"{plot}.png").stat().st_size > 10_000
    resolved = (out / "config.resolved.yaml").read_text()
    assert "lam_tar_resolved" in resolved and "resolved_start" in resolved


def test_invalid_experiment_names_the_key_and_line(tmp_path):
    text = experiment_file("indy7_singular_approach").read_text().replace("duration: 3.0", "duration: -1")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ExperimentConfigError, match=r"bad.yaml:\d+: field 'duration'"):
        load_experiment(bad)
    with pytest.raises(ExperimentConfigError, match=r"controllers\[1\].*'k_p'"):
        load_experiment(experiment_file("indy7_singular_approach"), ["controllers.1.k_p=-2"])
    with pytest.raises(ExperimentConfigError, match=r"controllers\[0\].*'potential'.*unknown potential.*'bogus'"):
        load_experiment(experiment_file("indy7_singular_approach"), ["controllers.0.potential=bogus"])
    with pytest.raises(ExperimentConfigError, match="not an index"):
        load_experiment(experiment_file("indy7_singular_approach"), ["controllers.7.k_p=2"])


@pytest.mark.parametrize("path", list(list_configs("experiments", dirs=[shipped_configs()]).values()),
                         ids=lambda p: p.stem)
def test_every_shipped_experiment_validates(path):
    from sim.experiment_config import TASK_KINDS

    spec, _ = load_experiment(path)
    if spec.kind != "safety":  # issue-7 tasks: typed params, validated with the file
        assert load_plain(path)["kind"] in TASK_KINDS
        return
    assert spec.controller_specs()


@pytest.fixture(scope="module")
def invariance_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("ch5")
    return {kind: run_experiment(experiment_file(f"indy7_invariance_{kind}"), out / kind, ["duration=2.5"], plots=False)
            for kind in ("safe", "dangerous")}


def _short_invariance_run(tmp_path_factory, kind, duration):
    return run_experiment(EXP / f"indy7_invariance_{kind}.yaml", tmp_path_factory.mktemp(f"ch5_{kind}"),
                          [f"duration={duration}"], plots=False)


@pytest.fixture(scope="module")
def safe_short(tmp_path_factory):
    """Until 1.4 s: y_r peaks at about 1.19 s."""
    return _short_invariance_run(tmp_path_factory, "safe", 1.4)


@pytest.fixture(scope="module")
def dangerous_short(tmp_path_factory):
    """Until 2.0 s: the SOCP runs from about 1.12 s to 1.46 s, h_p is below its threshold before
    1.8 s, the repulsive-only arm collides at about 1.83 s."""
    return _short_invariance_run(tmp_path_factory, "dangerous", 2.0)


@pytest.mark.slow
def test_chapter5_safe_state_keeps_the_danger_field_below_threshold(invariance_runs):
    check_safe_state(invariance_runs["safe"])


def test_chapter5_safe_state_keeps_the_danger_field_below_threshold_short(safe_short):
    check_safe_state(safe_short)


def check_safe_state(r):
    for label in ("repulsive only", "repulsive + preparatory"):
        y_r = _series(r, label, "y_r")
        assert np.nanmax(y_r) < 0.02, label  # forward invariance, up to the sampled loop's overshoot
        assert np.nanmax(y_r) > -0.05  # and the constraint did become active
        assert r.metrics[label]["collision"] is False


@pytest.mark.slow
def test_chapter5_dangerous_state_needs_the_preparatory_constraint(invariance_runs):
    check_dangerous_state(invariance_runs["dangerous"])


def test_chapter5_dangerous_state_needs_the_preparatory_constraint_short(dangerous_short):
    check_dangerous_state(dangerous_short)


def check_dangerous_state(r):
    rep, prep = r.metrics["repulsive only"], r.metrics["repulsive + preparatory"]
    assert rep["collision"] is True  # A_r = 0: the object passes through the tool
    assert prep["collision"] is False and prep["min_distance"] > 0.03
    mode = _series(r, "repulsive + preparatory", "mode")
    assert np.any(mode == 2)  # the SOCP (5.3.29) ran
    y_p = _series(r, "repulsive + preparatory", "y_p")
    assert y_p[0] > 1.0 and np.nanmin(y_p) < 0.0  # h_p driven below its threshold
    assert np.all(_series(r, "repulsive only", "mode") != 2)


@pytest.mark.slow
def test_chapter5_solvers_agree_on_the_same_run(tmp_path):
    check_solvers_agree(run_experiment(EXP / "indy7_invariance_solvers.yaml", tmp_path, ["duration=2.2"], plots=False))


def test_chapter5_solvers_agree_on_the_same_short_run(tmp_path):
    """Until 1.6 s at dt = 2 ms: through the corrective QP and the dangerous-state SOCP phases
    (about 1.12 s to 1.47 s)."""
    r = run_experiment(EXP / "indy7_invariance_solvers.yaml", tmp_path, ["duration=1.6", "dt=0.002"], plots=False)
    check_solvers_agree(r)
    for label in r.metrics:
        mode = _series(r, label, "mode")
        assert np.any(mode == 2), label  # the SOCP (5.3.29) ran in this short run too


def check_solvers_agree(r):
    """(The solve times of this run: benchmarks/bench_experiments.py, goal solve_time_mean < 2 ms.)"""
    key = "max_joint_deviation_from_osqp_analytic_socp"
    assert r.metrics["Clarabel + Clarabel SOCP"][key] < 1e-6
    assert r.metrics["analytic + analytic SOCP"][key] < 1e-6
    for m in r.metrics.values():
        assert m["collision"] is False


def check_fig_5_4(r):
    """Fig. 5.4: in the active phase (from h_r's first arrival within 0.01 of its threshold, about 1.1 s,
    until it first falls 0.05 below it, when the arm's retreat ends and the ball passes, about 4 s)
    repulsive-only lets h_p rise far past its threshold at the end; with the preparatory constraint h_p
    stays at or below it the whole active phase. (Afterwards h_p may rise, with the repulsive row out
    of reach: "not a problem since the repulsive constraint is no longer active", section 5.4.)"""
    peak = {}
    for label in ("repulsive only", "repulsive + preparatory"):
        y_r, y_p = _series(r, label, "y_r"), _series(r, label, "y_p")
        on = int(np.argmax(y_r >= -0.01))
        assert y_r[on] >= -0.01, label
        below = np.flatnonzero(y_r[on:] < -0.05)
        off = on + int(below[0]) if below.size else y_r.size
        peak[label] = np.nanmax(y_p[on:off])
        assert np.nanmax(y_r) < 0.02 and r.metrics[label]["collision"] is False, label
    assert peak["repulsive only"] > 1.0, peak
    assert peak["repulsive + preparatory"] < 2e-3, peak


@pytest.mark.slow
def test_chapter5_fig_5_4_preparatory_constraint_holds_h_p_in_the_active_phase(tmp_path):
    check_fig_5_4(run_experiment(experiment_file("indy7_invariance_safe"), tmp_path, plots=False))


def test_chapter5_fig_5_4_preparatory_constraint_holds_h_p_in_the_active_phase_at_4ms(tmp_path):
    check_fig_5_4(run_experiment(experiment_file("indy7_invariance_safe"), tmp_path, ["dt=0.004"], plots=False))


def test_pass_through_goes_on_past_the_point_and_refuses_a_stop_distance():
    """``pass_through: true``: the singular approach is a line through the point's initial position
    (Fig. 5.4's object), at the same speed after the arrival time; with a stop_distance it is refused."""
    spec, _ = load_experiment(EXP / "indy7_invariance_safe.yaml")
    robot = assemble(spec.robot)
    model = robot.to_pinocchio()
    points = {p.name: ControlPoint(frame=p.frame, link=p.link, offset=p.offset, name=p.name)
              for p in spec.control_points}
    (ball,), (entry,) = _build_objects(spec, model, points, _q0(spec, robot.dof))
    start = np.array(entry["trajectory"]["resolved_start"])
    d = np.array(entry["trajectory"]["resolved_direction"])
    for t in (1.0, 2.0, 3.0, 4.5):  # arrival at 0.6 m / 0.3 m/s = 2 s, then on along the same line
        s = ball.trajectory.state(t)
        np.testing.assert_allclose(s.position, start + 0.3 * t * d, atol=1e-12)
        np.testing.assert_allclose(s.velocity, 0.3 * d, atol=1e-12)
    with pytest.raises(ExperimentConfigError, match="stop_distance"):
        load_experiment(EXP / "indy7_invariance_safe.yaml", ["objects.0.trajectory.stop_distance=0.1"])
