"""Hard inputs to experiments: mutated experiment files and ``--set`` overrides, through
``load_experiment`` and the command line. Refused with a located error (file:line, or the
override) or still physically valid; never a traceback, never a NaN at t = 0."""
import re

import pytest

from modules.config_paths import find_config
from modules.errors import InvarianceError
from sim.cli import main
from sim.experiment_config import ExperimentConfigError, load_experiment
from tests.tool_modules import load_tool

FUZZ = load_tool("fuzz_inputs")
SINGULAR = find_config("experiments", "indy7_singular_approach")
INVARIANCE = find_config("experiments", "indy7_invariance_safe")


@pytest.mark.parametrize("path, override, message", [
    (SINGULAR, "duration=abc", "--set duration=abc: field 'duration': Input should be a valid number"),
    (SINGULAR, "robot.x=1", "--set robot.x=1: 'robot' is str 'indy7', not a mapping or a list: it has no key 'x'"),
    (SINGULAR, "q0_deg.1=.nan", "--set q0_deg.1=.nan: field 'q0_deg[1]': Input should be a finite number"),
    (SINGULAR, "controller_defaults.v_danger=.inf",
     "--set controller_defaults.v_danger=.inf: field 'controller_defaults.v_danger': Input should be a finite"),
    (SINGULAR, "controller_defaults.mu_threshold=.nan",
     "field 'controller_defaults.mu_threshold': Input should be a finite"),
    (SINGULAR, "controller_defaults.lam_tar=.nan", "field 'controller_defaults.lam_tar': Input should be a finite"),
    (SINGULAR, "objects.0.trajectory.hint=[.nan, 0, 1]",
     "field 'objects[0].trajectory.hint[0]': Input should be a finite"),
    (INVARIANCE, "controller_defaults.invariance.controller.socp_radius=.nan",
     "field 'controller_defaults.invariance.controller.socp_radius': Input should be a finite"),
    (INVARIANCE, "controller_defaults.invariance.controller.socp_radius=-1",
     "field 'controller_defaults.invariance.controller.socp_radius': controllers[0] (repulsive only): key "
     "'invariance.controller.socp_radius': Input should be greater than 0"),
    (INVARIANCE, "controllers.1.invariance.controller.use_preparatory=1", "Input should be a valid boolean"),
    (INVARIANCE, "controllers.1.invariance.controller.compiled_decision=2", "Input should be a valid boolean"),
    (INVARIANCE, "controllers.1.invariance.controller.sampled_margin=1", "Input should be a valid boolean"),
    (INVARIANCE, "controllers.1.invariance.controller.joint_limit_weights=0.5", "Input should be a valid boolean"),
    (SINGULAR, "dt=1e-9", "--set dt=1e-9: field 'dt': Input should be greater than or equal to 0.00001"),
    (SINGULAR, "dt=0.5", "--set dt=0.5: field 'dt': Input should be less than or equal to 0.1"),
    (SINGULAR, "duration=1e9", "--set duration=1e9: field 'duration': Input should be less than or equal to 3600"),
    (SINGULAR, "duration=true", "--set duration=true: field 'duration': Input should be a valid number"),
    (SINGULAR, "no_such_key=1", "--set no_such_key=1: field 'no_such_key': Extra inputs are not permitted"),
    (SINGULAR, "controllers.7.k_p=2", "--set controllers.7.k_p=2: '7' is not an index of 'controllers'"),
    (SINGULAR, "controllers.٠.k_p=2", "'٠' is not an index of 'controllers'"),
    (SINGULAR, "duration=[1", "--set duration=[1: the value is not valid YAML"),
    (SINGULAR, "=1", "--set =1: empty key"),
    (SINGULAR, "control_points.2.link=9",
     "--set control_points.2.link=9: field 'control_points[2].link': control point 'cp5': robot 'indy7' "
     "has links 1..6"),
    (SINGULAR, "control_points.2.link=true", "field 'control_points[2].link': Input should be a valid integer"),
    (SINGULAR, "q0_deg=[0, 0]", "field 'q0_deg': q0_deg: robot 'indy7' has 6 joints, got 2 values"),
    (SINGULAR, "q0_deg.1=-400", "field 'q0_deg[1]': q0 of joint 2 is outside its limits"),
    (SINGULAR, "controllers.1.label=repulsive only", "controller labels must be unique"),
    (SINGULAR, "objects.0.trajectory.point=cp9", "unknown control point 'cp9'"),
])
def test_bad_overrides_are_named(path, override, message):
    with pytest.raises(ExperimentConfigError) as err:
        load_experiment(path, [override])
    assert message in str(err.value), str(err.value)


def _mutated(tmp_path, old, new, source=SINGULAR):
    """The mutated file and the line of the last line of `new` in it."""
    text = source.read_text()
    assert old in text
    p = tmp_path / "mutated.yaml"
    p.write_text(text.replace(old, new, 1))
    return p, text[: text.index(old)].count("\n") + 1 + new.rstrip("\n").count("\n")


@pytest.mark.parametrize("old, new, field, reason", [
    ("q0_deg: [0, -45, 0, 0, 0, 0]", "q0_deg: [0, .nan, 0, 0, 0, 0]", "q0_deg[1]", "finite number"),
    ("duration: 3.0", "duration: .inf", "duration", "finite number"),
    ("dt: 0.001", "dt: 1e-9", "dt", "greater than or equal to 0.00001"),
    ("dt: 0.001", "dt: true", "dt", "valid number"),
    ("  - {name: cp5, link: 5}", "  - {name: cp5, link: 12}", "control_points[2].link", "has links 1..6"),
    ("  - {name: cp5, link: 5}", "  - {name: cp5, frame: nowhere}", "control_points[2].frame", "no frame 'nowhere'"),
    ("  - {name: cp3, link: 3}", "  - {name: cp2, link: 3}", "<root>", "control point names must be unique"),
    ("  mu_threshold: 0.2", "  mu_threshold: .nan", "controller_defaults.mu_threshold", "finite number"),
    ("  k_p: 0.5", "  k_p: -0.5", "controller_defaults.k_p", "greater than or equal to 0"),
    ("  - {label: repulsive + PSD,", "  - {label: repulsive only,", "controllers[1].label", "labels must be unique"),
    ("speed: 0.3, hint", "speed: 1e300, hint", "objects[0].trajectory.speed", "less than or equal to 100"),
    ("radius: 0.05", "radius: 0", "objects[0].radius", "greater than 0"),
    ("duration: 3.0\n", "duration: 3.0\nduration: 2.0\n", None, "duplicate key 'duration'"),
])
def test_bad_files_are_refused_at_their_line(tmp_path, old, new, field, reason):
    path, new_line = _mutated(tmp_path, old, new)
    with pytest.raises(InvarianceError) as err:
        load_experiment(path)
    msg = str(err.value)
    assert reason in msg, msg
    line = re.search(re.escape(str(path)) + r":(\d+): ", msg)
    assert line is not None, msg
    if field is not None:
        assert f"field '{field}'" in msg
    if field != "<root>":
        assert int(line.group(1)) == new_line


def test_invariance_constraint_numbers_are_checked_at_load_time(tmp_path):
    path, _ = _mutated(tmp_path, "        k1: 0.15", "        k1: .nan", INVARIANCE)
    with pytest.raises(ExperimentConfigError, match=r"mutated.yaml:\d+: field "
                                                    r"'controller_defaults.invariance.constraints\[0\].k1'"):
        load_experiment(path)
    path, _ = _mutated(tmp_path, "preparatory: {k: 0.0, lam_tar: 1.0,", "preparatory: {k: 0.0, lam_tar: -1.0,",
                       INVARIANCE)
    with pytest.raises(ExperimentConfigError, match=r"preparatory.lam_tar'.*greater than 0"):
        load_experiment(path)


def test_valid_overrides_still_load():
    spec, data = load_experiment(SINGULAR, ["dt=1e-4", "duration=0.5", "q0_deg.1=-40",
                                            "controllers.1.k_p=2", "objects.0.trajectory.hint=null"])
    assert spec.dt == 1e-4 and spec.duration == 0.5 and spec.controller_specs()[1].k_p == 2
    assert data["objects"][0]["trajectory"]["hint"] is None


def test_cli_refuses_with_rc_2_and_one_line(capsys):
    assert main(["run", str(SINGULAR), "--set", "robot.x=1", "--no-plots", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["invariance run: error: --set robot.x=1: 'robot' is str 'indy7', not a mapping or a list: "
                   "it has no key 'x'"]
    assert main(["run", str(SINGULAR), "--set=duration=abc", "--no-plots", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--set duration=abc: field 'duration': Input should be a valid number" in err[0]


@pytest.mark.parametrize("samples", ["0", "-5", "x", "1.5"])
def test_indices_samples_must_be_positive(samples, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["indices", "modman6", "--samples", samples])
    assert exc.value.code == 2
    assert "--samples: expected a positive whole number" in capsys.readouterr().err


def test_out_naming_an_existing_file_is_refused(tmp_path, capsys):
    from sim import Experiment

    f = tmp_path / "taken"
    f.write_text("x")
    exp = Experiment.load("planar2_singular", ["duration=0.01"])
    with pytest.raises(InvarianceError, match="exists and is not a directory"):
        exp.run(out=f)
    assert main(["run", "planar2_singular", "--out", str(f), "--set", "duration=0.01", "--quiet"]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err


def test_seeded_experiment_mutations_are_refused_or_valid(tmp_path):
    counts = FUZZ.run_experiments(40, seed=5, tmp=tmp_path)
    assert FUZZ.bad_counts(counts) == dict.fromkeys(FUZZ.BAD, 0), counts
    assert counts["refused"] > 10 and counts["cli_refused"] > 0


@pytest.mark.slow
def test_seeded_experiment_mutations_large(tmp_path):
    counts = FUZZ.run_experiments(400, seed=6, tmp=tmp_path)
    assert FUZZ.bad_counts(counts) == dict.fromkeys(FUZZ.BAD, 0), counts
