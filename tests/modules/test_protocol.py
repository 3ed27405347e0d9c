"""The five-digit connection protocol (Fig. 3.4): parsing, formatting, property-based validity."""
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modules import ProtocolError, assemble, default_catalog, format_chain, parse_chain
from modules.protocol import parse_name_chain

THESIS = "00010-21114-00212-22214-00512-23112-00101"


def test_thesis_example_round_trips_and_assembles_six_dof():
    codes = parse_chain(THESIS)
    assert format_chain(codes) == THESIS
    assert [c.module_id for c in codes] == [0, 211, 2, 222, 5, 231, 1]
    assert [c.offset_deg for c in codes] == [None, 180, 90, 180, 90, 90, 0]
    robot = assemble(THESIS)
    assert robot.dof == 6
    assert [m.module.name for m in robot.modules] == ["Base", "LargeA", "LinkA", "MedB", "LinkB", "SmallA", "Dummy"]


def test_names_with_options_give_the_same_robot_as_codes():
    names = "Base-LargeA:1:180-LinkA:1:90-MedB:1:180-LinkB:1:90-SmallA:1:90-Dummy"
    assert format_chain(parse_name_chain(names, default_catalog())) == THESIS
    plain = parse_name_chain("Base-LargeA-LinkA-MedB-LinkB-SmallA-Dummy", default_catalog())
    assert format_chain(plain) == "00010-21111-00211-22211-00511-23111-00101"


@pytest.mark.parametrize(
    "chain, fragment",
    [
        ("00010-2111-00101", "'2111' at position 2 of 3: a code is five digits"),
        ("00010-21a14-00101", "'21a14' at position 2 of 3: a code is five digits (IIITO), got non-digit character 'a'"),
        ("00010-21113-00101", "'21113' at position 2 of 3: offset digit '3'"),
        ("00010-99914-00101", "'99914' at position 2 of 3: unknown module ID 999"),
        ("00010-21134-00101", "'21134' at position 2 of 3: module LargeA (211) has no branch 3"),
        ("00010-00401-00212-00101", "'00401' at position 2 of 4: Gripper (004) ends a chain"),
        ("21114-00212-00101", "'21114' at position 1 of 3: a chain must start with a base module"),
        ("00010-00011-00101", "'00011' at position 2 of 3: Base (000) branch 1 has no parent port"),
        ("00010-21110-00101", "'21110' at position 2 of 3: offset digit 0 means 'no parent'"),
        ("00011-21114-00101", "'00011' at position 1 of 3: the base has no parent"),
        ("00010--00101", "empty code"),
    ],
)
def test_bad_chains_are_refused_naming_code_and_position(chain, fragment):
    with pytest.raises(ProtocolError) as err:
        assemble(chain)
    assert fragment in str(err.value)


# ------------------------------------------------------------------ property-based
CAT = default_catalog()
MIDDLE = [m for m in CAT.by_id.values() if m.kind in ("joint", "link") and m.id < 900]
ENDS = [CAT.get("Dummy"), CAT.get("Gripper")]
OFFSETS = [1, 2, 4, 8]


@st.composite
def valid_chains(draw):
    mids = draw(st.lists(st.sampled_from(MIDDLE), min_size=1, max_size=7))
    if not any(m.n_joints for m in mids):  # a robot needs a joint (a rigid assembly is refused)
        mids.insert(draw(st.integers(0, len(mids))), draw(st.sampled_from([m for m in MIDDLE if m.n_joints])))
    codes = ["00010"]
    for m in mids:
        codes.append(f"{m.id:03d}{draw(st.sampled_from(sorted(m.branches)))}{draw(st.sampled_from(OFFSETS))}")
    end = draw(st.sampled_from(ENDS))
    codes.append(f"{end.id:03d}0{draw(st.sampled_from(OFFSETS))}")
    return "-".join(codes)


@settings(max_examples=60, deadline=None)
@given(valid_chains())
def test_random_valid_chains_assemble(chain):
    robot = assemble(chain)
    codes = parse_chain(chain)
    assert format_chain(codes) == chain
    expected_dof = sum(CAT.by_id[c.module_id].n_joints for c in codes if CAT.by_id[c.module_id].kind != "gripper")
    assert robot.dof == expected_dof
    assert robot.total_mass == pytest.approx(sum(CAT.by_id[c.module_id].mass for c in codes))


CORRUPTIONS = ["unknown_id", "bad_offset", "bad_branch", "letter", "short", "end_in_middle", "no_base"]


@settings(max_examples=80, deadline=None)
@given(valid_chains(), st.sampled_from(CORRUPTIONS), st.data())
def test_random_corrupted_chains_are_refused(chain, how, data):
    codes = chain.split("-")
    pos = data.draw(st.integers(1, len(codes) - 2))  # a middle module (0-based index)
    c = codes[pos]
    if how == "unknown_id":
        bad = data.draw(st.sampled_from(["999", "123", "777"])) + c[3:]
        expect = f"unknown module ID {bad[:3]}"
    elif how == "bad_offset":
        bad = c[:4] + data.draw(st.sampled_from("35679"))
        expect = f"offset digit '{bad[4]}'"
    elif how == "bad_branch":
        bad = c[:3] + data.draw(st.sampled_from("3456789")) + c[4]
        expect = f"has no branch {bad[3]}"
    elif how == "letter":
        bad = c[:2] + "x" + c[3:]
        expect = "non-digit character 'x'"
    elif how == "short":
        bad = c[:4]
        expect = "a code is five digits"
    elif how == "end_in_middle":
        bad = data.draw(st.sampled_from(["00101", "00402"]))
        expect = "ends a chain"
    else:  # no base: drop the first code
        codes = codes[1:]
        pos, bad = 0, codes[0]
        expect = "a chain must start with a base module"
    codes[pos] = bad
    corrupted = "-".join(codes)
    with pytest.raises(ProtocolError) as err:
        assemble(corrupted)
    msg = str(err.value)
    assert f"'{bad}' at position {pos + 1} of {len(codes)}" in msg
    assert expect in msg
