"""Every user error of the command line is one line on stderr and exit code 2, never a traceback;
``--debug`` shows the traceback; an internal error is exit code 1 with a hint to ``--debug``."""
import pytest

from sim.cli import main


@pytest.fixture
def regular_file(tmp_path):
    path = tmp_path / "a_file"
    path.write_text("mine\n")
    return path


@pytest.fixture
def bad_yaml(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\nkind: safety\n  bad: [\n")
    return path


SHORT = ["--set", "duration=0.05", "--no-plots", "--quiet"]

CASES = {
    "out is a regular file": (lambda f, y, t: ["run", "planar2_singular", *SHORT, "--out", str(f)],
                              "exists and is not a directory"),
    "unknown experiment": (lambda f, y, t: ["run", "no_such_experiment"], "unknown experiment 'no_such_experiment'"),
    "--set without =": (lambda f, y, t: ["run", "planar2_singular", "--set", "duration"], "expected key=value"),
    "--set not YAML": (lambda f, y, t: ["run", "planar2_singular", "--set", "duration=[1"],
                       "--set duration=[1: the value is not valid YAML"),
    "--set unknown key": (lambda f, y, t: ["run", "planar2_singular", "--set", "no_such_key=1"], "no_such_key"),
    "--set wrong type": (lambda f, y, t: ["run", "planar2_singular", "--set", "duration=abc"], "duration"),
    "experiment file not YAML": (lambda f, y, t: ["run", str(y)], "invalid YAML"),
    "assemble unknown robot": (lambda f, y, t: ["assemble", "no_such_robot"], "unknown robot 'no_such_robot'"),
    "assemble bad code": (lambda f, y, t: ["assemble", "00010-99999"], "connection code '99999'"),
    "indices nothing to compare": (lambda f, y, t: ["indices", "planar2"],
                                   "error: no robot to compare 'planar2' with: give --compare ROBOT"),  # no quotes
    "indices unknown robot": (lambda f, y, t: ["indices", "no_such_robot", "--compare", "modman6"],
                              "unknown robot 'no_such_robot'"),
    "regress unknown experiment": (lambda f, y, t: ["regress", "no_such_experiment", "--out", str(t / "reg")],
                                   "unknown experiment 'no_such_experiment'"),
    "regress unknown experiment after a known one": (
        lambda f, y, t: ["regress", "planar2_singular", "no_such_experiment", "--out", str(t / "reg")],
        "unknown experiment 'no_such_experiment'"),
    "regress out is a regular file": (lambda f, y, t: ["regress", "planar2_singular", "--out", str(f)],
                                      "exists and is not a directory"),
    # misspelled names: the one "did you mean" helper (modules.suggestions) everywhere a name is looked up
    "run misspelled experiment": (lambda f, y, t: ["run", "indy7_singular_aproach"],
                                  "unknown experiment 'indy7_singular_aproach'; did you mean indy7_singular_approach"),
    "assemble misspelled robot": (lambda f, y, t: ["assemble", "indy8"], "unknown robot 'indy8'; did you mean indy7?"),
    "assemble robot in the wrong case": (lambda f, y, t: ["assemble", "Modman6"], "did you mean modman6"),
    "assemble misspelled module": (lambda f, y, t: ["assemble", "Base-LargA-LinkA-Dummy"],
                                   "unknown module name 'LargA'; did you mean LargeA"),
    "indices misspelled robot": (lambda f, y, t: ["indices", "planar3"],
                                 "unknown robot 'planar3'; did you mean planar2?"),
    "indices misspelled comparison": (lambda f, y, t: ["indices", "modman6", "--compare", "modman6_no_ofset"],
                                      "did you mean modman6_no_offset"),
    "regress misspelled experiment": (lambda f, y, t: ["regress", "planar2_singlar", "--out", str(t / "reg")],
                                      "did you mean planar2_singular"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_user_error_is_one_line_and_exit_code_2(case, regular_file, bad_yaml, tmp_path, capsys):
    make, expected = CASES[case]
    argv = make(regular_file, bad_yaml, tmp_path)
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"invariance {argv[0]}: error: ") and expected in lines[0], lines[0]
    assert "Traceback" not in captured.err + captured.out
    assert regular_file.read_text() == "mine\n"  # a file named as --out is left alone
    assert not (tmp_path / "reg").exists()  # a regression with a bad name runs nothing, writes nothing


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_shows_the_traceback(where, capsys):
    argv = ["run", "no_such_experiment"]
    argv = ["--debug", *argv] if where == "before" else [*argv, "--debug"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "ExperimentConfigError" in err
    assert err.splitlines()[-1].startswith("invariance run: error: unknown experiment 'no_such_experiment'")


def test_an_internal_error_is_one_line_exit_code_1_with_a_hint(monkeypatch, capsys):
    import modules

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(modules, "assemble", broken)
    assert main(["assemble", "modman6"]) == 1
    err = capsys.readouterr().err
    assert err.splitlines() == ["invariance assemble: internal error: ZeroDivisionError: a bug "
                                "(run with --debug for the traceback)"]
    assert main(["--debug", "assemble", "modman6"]) == 1
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "raise ZeroDivisionError" in err
    assert err.splitlines()[-1] == "invariance assemble: internal error: ZeroDivisionError: a bug"


def test_ctrl_c_outside_a_run_is_one_line_and_exit_code_130(monkeypatch, capsys):
    import modules

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(modules, "assemble", interrupted)
    assert main(["assemble", "modman6"]) == 130
    assert capsys.readouterr().err.splitlines() == ["invariance assemble: interrupted"]
