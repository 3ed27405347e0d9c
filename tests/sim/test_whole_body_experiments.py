"""``whole_body: true`` in experiment files: the scenario of ``indy7_baselines`` where the fixed
control points are blind (the ball reaches link 6 while cp5 is still far) and the whole-body
controllers avoid; the key and the capsule object in the schema (errors at file:line); a capsule
object in a run."""
from __future__ import annotations

import numpy as np
import pytest

from modules.config_paths import shipped_configs
from sim.experiment import Experiment
from sim.experiment_config import ExperimentConfigError, load_experiment

BASELINES = shipped_configs() / "experiments" / "indy7_baselines.yaml"
ONE = "controllers=[{label: repulsive only, potential: null}]"


def _run(overrides):
    return Experiment.load("indy7_baselines", overrides).run().metrics


def test_whole_body_avoids_where_the_points_are_blind_fast():
    """The ball at 1 m/s (0.55 s), repulsive-only: it collides with link 6 from the fixed points,
    avoids with whole-body."""
    common = ["duration=0.55", "objects.0.trajectory.speed=1.0", "controller_defaults.lam_tar=1.0", ONE]
    fixed = _run(common)["repulsive only"]
    whole = _run(common + ["controller_defaults.whole_body=true"])["repulsive only"]
    assert fixed["collision"] and fixed["min_distance"] < -0.03
    assert not whole["collision"] and whole["min_distance"] > 0.03


@pytest.mark.slow
def test_whole_body_avoids_where_the_points_are_blind():
    """The shipped scenario (0.3 m/s, 3 s), all four controllers: three collide from the fixed
    points (the ball reaches link 6), none with whole-body; the filters then hold d_s = d_safe =
    0.05 m from the links' surfaces (to 1 cm)."""
    fixed = _run([])
    whole = _run(["controller_defaults.whole_body=true"])
    for label in ("repulsive only", "velocity damper", "distance CBF"):
        assert fixed[label]["collision"] and fixed[label]["min_distance"] < -0.03, label
    for label, m in whole.items():
        assert not m["collision"] and m["min_distance"] > 0.04, label
    assert whole["repulsive + PSD"]["min_distance"] > fixed["repulsive + PSD"]["min_distance"]


def test_whole_body_key_in_the_schema(tmp_path):
    spec, _ = load_experiment(BASELINES)
    assert not any(c.whole_body for c in spec.controller_specs())  # the default: the control points
    spec, _ = load_experiment(BASELINES, ["controllers.2.whole_body=true"])
    assert [c.whole_body for c in spec.controller_specs()] == [False, False, True, False]
    with pytest.raises(ExperimentConfigError, match=r"controllers\[0\].*whole_body.*boolean"):
        load_experiment(BASELINES, ["controllers.0.whole_body=3"])
    text = BASELINES.read_text().replace("  - {label: repulsive only, potential: null, color: tab:gray}",
                                         "  - {label: repulsive only, type: preparatory, whole_body: true}")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ExperimentConfigError, match=r"bad.yaml:\d+.*whole_body: not available for a controller of "
                                                    r"type 'preparatory'"):
        load_experiment(bad).controller_specs()


def test_capsule_objects_in_the_schema(tmp_path):
    cap = ["objects.0.shape=capsule", "objects.0.length=0.3", "objects.0.axis=[1, 0, 0]"]
    spec, _ = load_experiment(BASELINES, cap)
    assert spec.objects[0].shape == "capsule" and spec.objects[0].length == 0.3
    with pytest.raises(ExperimentConfigError, match=r"objects\[0\].*a capsule needs its length"):
        load_experiment(BASELINES, ["objects.0.shape=capsule"])
    with pytest.raises(ExperimentConfigError, match=r"objects\[0\].*axis.*must be non-zero"):
        load_experiment(BASELINES, cap[:2] + ["objects.0.axis=[0, 0, 0]"])
    with pytest.raises(ExperimentConfigError, match=r"objects\[0\].*length is a key of a capsule, not of a sphere"):
        load_experiment(BASELINES, ["objects.0.length=0.3"])


def test_a_forearm_run_whole_body():
    """A capsule (a forearm, 30 cm, across the arm) approaching link 6: the world measures it, the
    whole-body velocity damper keeps it off."""
    res = Experiment.load("indy7_baselines", [
        "duration=0.8", "objects.0.trajectory.speed=0.6", "objects.0.shape=capsule", "objects.0.radius=0.04",
        "objects.0.length=0.3", "objects.0.axis=[0, 1, 0]",
        "controllers=[{label: velocity damper, type: velocity_damper, whole_body: true}]"]).run()
    m = res.metrics["velocity damper"]
    assert not m["collision"] and 0.03 < m["min_distance"] < 0.3
    a = res.recorders["velocity damper"].arrays()
    assert "cp_distance_link6" in a and np.nanmin(a["cp_distance_link6"]) > 0.03


INV = ("{label: %s, type: invariance, whole_body: %s, invariance: {lookahead: [], "
       "constraints: [{type: danger_field, k1: 0.15, k2: 0.05, gamma: 1.0, eps: 0.001, threshold: 1.0, "
       "preparatory: {k: 0.0, lam_tar: %s, threshold: 0.3}}], "
       "controller: {solver: osqp, socp_radius: 20.0, accel_lower: -40.0, accel_upper: 40.0, use_preparatory: %s, "
       "object_size: true}, "
       "nominal: {q_ref: q0, kp: 4.0, kd: 4.0}}}")


def _invariance(prep: str = "false", lam: str = "1.0") -> str:
    """The invariance controller of the shipped indy7_invariance_* experiments (the thesis's rows, no
    look-ahead copies) on the control points and on the whole body, side by side, with x from the
    ball's surface (``object_size: true``)."""
    return f"controllers=[{INV % ('fixed', 'false', lam, prep)}, {INV % ('whole', 'true', lam, prep)}]"


def test_whole_body_invariance_avoids_where_the_points_are_blind_fast():
    """indy7_baselines' ball (toward cp5 along its singular direction; it reaches link 6 first) at
    1.5 m/s, 0.45 s, the danger field (5.4.31) alone: it collides with the arm from the control
    points cp2, cp3, cp5 and stays off with whole_body (a point per link at its closest point)."""
    m = _run(["duration=0.45", "objects.0.trajectory.speed=1.5", _invariance()])
    assert m["fixed"]["collision"] and m["fixed"]["min_distance"] < -0.03
    assert not m["whole"]["collision"] and m["whole"]["min_distance"] > 0.05


@pytest.mark.slow
def test_whole_body_invariance_avoids_where_the_points_are_blind():
    """The same at the shipped 0.3 m/s for the whole 3 s, without and with the preparatory constraint:
    from the fixed points the ball reaches the arm with the danger field alone (measured -0.066 m) and,
    with the preparatory constraint, keeps 0.041 m (0.004 m with x to the ball's centre,
    ``object_size: false``; -0.038 m with the thesis's one-step rule); with whole_body it never
    reaches the arm, and the preparatory constraint matters as the thesis says (the ball comes along
    cp5's singular direction, where the danger rows lose their authority): measured 0.050 m with
    the danger field alone, 0.195 m with the preparatory constraint (0.016 and 0.130 m to the
    centre)."""
    alone = _run([_invariance()])
    prep = _run([_invariance("true")])
    assert alone["fixed"]["collision"] and alone["fixed"]["min_distance"] < -0.02
    assert prep["fixed"]["min_distance"] < 0.06
    assert not alone["whole"]["collision"] and alone["whole"]["min_distance"] > 0.03
    assert not prep["whole"]["collision"] and prep["whole"]["min_distance"] > 0.15
    assert prep["whole"]["min_distance"] > prep["fixed"]["min_distance"] + 0.1


def test_whole_body_invariance_in_the_schema(monkeypatch):
    """whole_body: true is accepted for type invariance; a preparatory lam_tar {factor, samples}
    resolves to factor · sup λ1 per link (whole body: body_lambda_supremum) or per control point
    (lambda_supremum), with the preparatory constraint's weight (the searches stubbed here: they are
    tested in tests/invariance); points with whole_body fail naming the controller."""
    import invariance.measures.whole_body as wb
    import sim.runner as runner
    from modules import assemble

    calls = []

    def stub(what):
        def sup(obj, lo, hi, weight, samples):
            calls.append((what, weight, samples))
            return np.arange(1.0, 1.0 + (len(obj.links) if what == "body" else len(obj)))
        return sup

    monkeypatch.setattr(wb, "body_lambda_supremum", stub("body"))
    monkeypatch.setattr(runner, "lambda_supremum", stub("points"))
    spec, _ = load_experiment(BASELINES, ["duration=0.01", _invariance("true", "{factor: 1.5, samples: 50}")])
    fixed, whole = spec.controller_specs()
    assert whole.whole_body and whole.type == "invariance" and not fixed.whole_body
    robot = assemble("indy7")
    model = robot.to_pinocchio()
    body = runner.whole_body(whole, model, robot, spec)
    cfg = runner._invariance_config(whole, spec, np.zeros(6), model, robot, body)
    assert cfg["constraints"][0]["preparatory"]["lam_tar"] == list(1.5 * np.arange(1.0, 1.0 + len(body.links)))
    cfg = runner._invariance_config(fixed, spec, np.zeros(6), model, robot, None)
    assert cfg["constraints"][0]["preparatory"]["lam_tar"] == [1.5, 3.0, 4.5]  # cp2, cp3, cp5
    assert calls == [("body", "kinematic", 50), ("points", "kinematic", 50)]
    with pytest.raises(ExperimentConfigError, match=r"lam_tar.*factor"):
        load_experiment(BASELINES, [_invariance("true", "{factor: 0.5}")])
    bad = INV % ("whole", "true", "1.0", "false")
    bad = bad.replace("{type: danger_field,", "{type: danger_field, points: [cp5],")
    with pytest.raises(ExperimentConfigError, match=r"controller 'whole'.*points \['cp5'\] with whole_body"):
        Experiment.load("indy7_baselines", ["duration=0.01", f"controllers=[{bad}]"]).run()
