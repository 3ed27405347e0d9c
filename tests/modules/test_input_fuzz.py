"""Hard inputs to the modeling layer: connection chains of any length and script, and module files
with one mutated number, key or name. Nothing raises but an InvarianceError, nothing wrong is
accepted (tools/fuzz_inputs.py runs the large counts)."""
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modules import (
    AssemblyError,
    InvarianceError,
    ModuleDefinitionError,
    ProtocolError,
    assemble,
    format_chain,
    load_module,
    parse_chain,
)
from modules.config_paths import find_config
from modules.protocol import looks_like_code_chain, parse_name_chain
from modules.yaml_lines import LocatedYaml
from tests.tool_modules import load_tool

FUZZ = load_tool("fuzz_inputs")
LARGE_A = find_config("modules", "LargeA").read_text()
THESIS = "00010-21114-00212-22214-00512-23112-00101"


def _assemble_outcome(text: str) -> str:
    try:
        assemble(text)
    except InvarianceError:
        return "refused"
    return "accepted"


# ------------------------------------------------------------------ (a) chains
@settings(max_examples=150, deadline=None)
@given(st.text(max_size=600))
def test_any_text_is_a_robot_or_an_invariance_error(text):
    outcome = _assemble_outcome(text)  # any other exception fails the test
    if outcome == "accepted":
        assert not FUZZ._non_ascii_digit(text), f"{text!r}: accepted with non-ASCII digits"


@settings(max_examples=60, deadline=None)
@given(st.text(alphabet=st.sampled_from(list("0123456789-") + ["٣", "５", "-", "–"]), min_size=250, max_size=6000))
def test_very_long_chains_are_parsed_as_chains_not_file_names(text):
    _assemble_outcome(text)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(sorted(FUZZ.UNICODE_DIGITS[3] + FUZZ.OTHER_DIGITS)), st.integers(0, 4))
def test_a_digit_of_another_script_is_refused_with_code_and_position(digit, k):
    code = "21114"
    bad = code[:k] + digit + code[k + 1:]
    with pytest.raises(ProtocolError) as err:
        assemble(f"00010-{bad}-00101")
    assert f"connection code {bad!r} at position 2 of 3" in str(err.value)


def test_non_ascii_digits_named_in_the_message():
    with pytest.raises(ProtocolError, match=r"connection code '2٣214' at position 2 of 7: .*non-digit character '٣'"):
        assemble("00010-2٣214-00212-22214-00512-23112-00101")
    assert looks_like_code_chain("٠٠٠١٠-21114")  # meant as codes, refused as codes
    with pytest.raises(ProtocolError, match=r"connection code '٠٠٠١٠' at position 1 of 3"):
        assemble("٠٠٠١٠-21114-00101")
    cat = FUZZ.default_catalog()
    with pytest.raises(ProtocolError, match="tree '١' is not one digit"):
        parse_name_chain("Base-LargeA:١:180-Dummy", cat)
    for deg in ("١٨٠", "1_80", " 180", "+" + "9" * 400):
        with pytest.raises(ProtocolError, match="offset .* is not one of 0, 90, 180, 270"):
            parse_name_chain(f"Base-LargeA:1:{deg}-Dummy", cat)


@pytest.mark.parametrize("text", ["0" * 300, "00010-" * 80 + "00101", "x" * 300, "x" * 300 + ".yaml",
                                  "modman6\x00", "a/" + "b" * 300, "\x00.yaml"])
def test_names_no_file_system_can_hold_are_refused_without_oserror(text):
    with pytest.raises(InvarianceError):
        assemble(text)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.sampled_from(["21114", "21121", "00212", "22214", "00512", "23112", "41118", "11111"]),
                min_size=1, max_size=40), st.sampled_from(["00101", "00402"]))
def test_chains_of_valid_codes_round_trip(middle, end):
    chain = "-".join(["00010"] + middle + [end])
    assert format_chain(parse_chain(chain)) == chain
    try:
        robot = assemble(chain)
    except (ProtocolError, AssemblyError):  # e.g. only rigid modules: refused by assembly, not a crash
        return
    assert robot.dof == sum(FUZZ.default_catalog().by_id[int(c[:3])].n_joints for c in middle + [end]
                            if int(c[:3]) != 4)


def test_seeded_chain_fuzz_has_no_traceback_and_no_silent_acceptance():
    counts = FUZZ.run_chains(400, seed=1)
    assert FUZZ.bad_counts(counts) == dict.fromkeys(FUZZ.BAD, 0), counts
    assert counts["accepted"] > 50 and counts["refused"] > 200


@pytest.mark.slow
def test_seeded_chain_fuzz_large():
    counts = FUZZ.run_chains(10_000, seed=2)
    assert FUZZ.bad_counts(counts) == dict.fromkeys(FUZZ.BAD, 0), counts


# ------------------------------------------------------------------ (b) module files
def _write(tmp_path, text):
    p = tmp_path / "LargeA.yaml"
    p.write_text(text)
    return p


def _line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


@pytest.mark.parametrize("old, new, field, reason", [
    ("    mass: 2.4", "    mass: .nan", "links[1].mass", "finite number"),
    ("    mass: 2.4", "    mass: 1e300", "links[1].mass", "less than or equal to 10000"),
    ("    mass: 2.4", "    mass: true", "links[1].mass", "valid number"),
    ("    mass: 2.4", "    mass: '2.4'", "links[1].mass", "valid number"),
    ("inertia: [0.003815, 0.003815", "inertia: [.inf, 0.003815", "links[1].inertia[0]", "finite number"),
    ("inertia: [0.003815, 0.003815", "inertia: [1e300, 0.003815", "links[1].inertia[0]", "less than or equal"),
    ("{shape: cylinder, radius: 0.065, length: 0.08", "{shape: cylinder, radius: .nan, length: 0.08",
     "links[1].collision[0].radius", "finite number"),
    ("    limits_deg: [-170, 170]  # assumed (not given in the thesis)\n    velocity_limit_deg_s: 253.56"
     "  # 42.26 rpm, thesis Table 2.2\n    torque_limit: 157  # peak torque, thesis Table 2.2 (rated 93.9 N m)\n"
     "    gear_ratio: 100.0  # 1:100 harmonic drive, thesis Table 2.2\n    rotor_inertia: 0.0001",
     "    limits_deg: [-1e9, 1e9]  # assumed (not given in the thesis)\n    velocity_limit_deg_s: 253.56"
     "  # 42.26 rpm, thesis Table 2.2\n    torque_limit: 157  # peak torque, thesis Table 2.2 (rated 93.9 N m)\n"
     "    gear_ratio: 100.0  # 1:100 harmonic drive, thesis Table 2.2\n    rotor_inertia: 0.0001",
     "joints[0].limits_deg[0]", "greater than or equal to -3600"),
    ("    axis: [1, 0.0, 0.0]", "    axis: [.nan, 0.0, 0.0]", "joints[1].axis[0]", "finite number"),
    ("    gear_ratio: 100.0  # 1:100 harmonic drive, thesis Table 2.2\n    rotor_inertia: 0.0001  # kg m^2, "
     "frameless motor TBMS-7615A: assumed (not given in the thesis)\n    stiffness: 20000  # N m/rad, torsion bar "
     "(section 2.2.1): assumed (not given in the thesis)\n  - name: j2",
     "    gear_ratio: true\n    rotor_inertia: 0.0001  # kg m^2, "
     "frameless motor TBMS-7615A: assumed (not given in the thesis)\n    stiffness: 20000  # N m/rad, torsion bar "
     "(section 2.2.1): assumed (not given in the thesis)\n  - name: j2", "joints[0].gear_ratio", "valid number"),
    ("id: 211", "id: true", "id", "valid integer"),
    ("  - [1, 0]\n  - [1, 1]", "  - [true, 0]\n  - [1, 1]", "incidence[0][0]", "valid integer"),
    ("    torque_limit: 157", "    torque_limit: .inf", "joints[0].torque_limit", "finite number"),
])
def test_non_finite_out_of_range_and_boolean_numbers_are_refused_at_their_line(tmp_path, old, new, field, reason):
    assert old in LARGE_A
    text = LARGE_A.replace(old, new, 1)
    path = _write(tmp_path, text)
    with pytest.raises(ModuleDefinitionError) as err:
        load_module(path)
    msg = str(err.value)
    assert f"field '{field}'" in msg and reason in msg, msg
    line = int(re.search(re.escape(str(path)) + r":(\d+):", msg).group(1))
    assert line == _line_of(text, new.splitlines()[0].strip())


def test_duplicate_keys_are_refused_at_the_duplicate(tmp_path):
    text = LARGE_A.replace("    mass: 2.4\n", "    mass: 2.4\n    mass: 2.5\n", 1)
    path = _write(tmp_path, text)
    with pytest.raises(InvarianceError, match=rf"{re.escape(str(path))}:{_line_of(text, 'mass: 2.5')}: "
                                              r"duplicate key 'mass' \(first given on line \d+\)") as err:
        load_module(path)
    assert isinstance(err.value, SyntaxError)  # what the loader raised before it was typed
    flow = LARGE_A.replace("{name: p0, link: l0,", "{name: p0, name: p9, link: l0,", 1)
    with pytest.raises(InvarianceError, match=r":\d+: duplicate key 'name'"):
        load_module(_write(tmp_path, flow))
    with pytest.raises(InvarianceError, match=r"duplicate key 1"):
        LocatedYaml("branches:\n  1: a\n  1: b\n", "x.yaml")


def test_duplicate_joint_link_and_port_names_are_refused(tmp_path):
    for old, new, field in (("  - name: j2", "  - name: j1", "joints[1].name"),
                            ("  - name: l1", "  - name: l0", "links[1].name"),
                            ("  - {name: p1,", "  - {name: p0,", "ports[1].name")):
        with pytest.raises(ModuleDefinitionError, match=rf"field '{re.escape(field)}': duplicate"):
            load_module(_write(tmp_path, LARGE_A.replace(old, new, 1)))


def test_exponent_without_a_dot_is_a_number():
    doc = LocatedYaml("a: 1e-5\nb: -2E3\nc: .inf\n")
    assert doc.data["a"] == 1e-5 and doc.data["b"] == -2000.0 and math.isinf(doc.data["c"])


def test_invalid_yaml_is_one_located_line(tmp_path):
    with pytest.raises(InvarianceError) as err:
        load_module(_write(tmp_path, LARGE_A.replace("id: 211", "id: [211")))
    assert "\n" not in str(err.value) and re.search(r"LargeA.yaml:\d+: invalid YAML", str(err.value))


def test_pinocchio_failures_become_assembly_errors(monkeypatch):
    import modules.pinocchio_model as pm

    def boom(robot):
        raise RuntimeError("The input inertia\nis not valid")

    monkeypatch.setattr(pm, "robot_to_pinocchio", boom)
    with pytest.raises(AssemblyError, match="no Pinocchio model: The input inertia is not valid"):
        assemble(THESIS).to_pinocchio()


def test_a_non_finite_model_is_refused_by_the_summary(monkeypatch, capsys):
    from modules.robot import Robot
    from sim.cli import main

    monkeypatch.setattr(Robot, "mass_matrix", lambda self, q, **kw: np.full((self.dof, self.dof), np.nan))
    with pytest.raises(AssemblyError, match="mass matrix q0 is not finite"):
        assemble(THESIS).summary()
    assert main(["assemble", THESIS]) == 2
    err = capsys.readouterr()
    assert "nan" not in err.out.lower()
    assert "mass matrix q0 is not finite" in err.err


def test_serial_robot_files_are_checked_too(tmp_path):
    text = find_config("robots", "planar2").read_text()
    for old, new, fragment in (("limit_deg: 180.0, velocity_deg_s: 180.0, effort: 100.0}",
                                "limit_deg: 180.0, velocity_deg_s: .nan, effort: 100.0}", "finite number"),
                               ("axis: [0.0, 0.0, 1.0], limit_deg", "axis: [0.0, 0.5, 1.0], limit_deg", "unit vector"),
                               ("name: joint2,", "name: joint1,", "joint names must be unique"),
                               ("radius: 0.05}]}", "radius: true}]}", "valid number"),
                               ("link1: {mass: 1.0,", "link1: {mass: 1e300,", "less than or equal")):
        assert old in text
        p = tmp_path / "bad_planar.yaml"
        p.write_text(text.replace(old, new, 1))
        with pytest.raises(InvarianceError, match=fragment):
            assemble(str(p))


def test_seeded_module_mutations_are_refused_or_valid(tmp_path):
    counts = FUZZ.run_modules(30, seed=3, tmp=tmp_path)
    assert FUZZ.bad_counts(counts) == dict.fromkeys(FUZZ.BAD, 0), counts
    assert counts["refused"] > 10


@pytest.mark.slow
def test_seeded_module_mutations_large(tmp_path):
    counts = FUZZ.run_modules(400, seed=4, tmp=tmp_path)
    assert FUZZ.bad_counts(counts) == dict.fromkeys(FUZZ.BAD, 0), counts
