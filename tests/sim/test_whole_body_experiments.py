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
