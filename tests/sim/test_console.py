"""The command line's summary: human numbers, aligned tables, no columns that do not apply."""
import re

from sim.console import format_table, human, metrics_listing, safety_table


def test_human_numbers():
    assert human(149172336451.75, 2) == "1.49e+11"
    assert human(13.517316552209442, 2) == "13.52"
    assert human(-0.058078496123285965, 4) == "-0.0581"
    assert human(3.2e-7) == "3.2e-07" and human(0.0) == "0.000"
    assert human(float("nan")) == human(float("inf")) == human(None) == "-"
    assert human(True) == "yes" and human(3000) == "3000" and human("ball") == "ball"
    assert human([0.02, -1e-9]) == "[0.020, -1e-09]"


def test_table_columns_stay_aligned_past_32_characters():
    long = "repulsive + squared directional manipulability (k = 0.5)"  # 57 characters
    text = format_table(["controller", "min dist [m]"], [["short", "0.1"], [long, "-0.0581"]])
    lines = text.splitlines()
    assert len({len(ln) for ln in lines}) == 1  # every line ends in the same column (right-aligned numbers)
    assert lines[2].startswith("short ") and lines[3].startswith(long + "  ")
    assert lines[2].index("0.1") + 3 == lines[3].index("-0.0581") + 7


HIER = {"min_distance": -0.058, "collision": True, "first_contact_time": 1.397, "max_V_r_max": 149172336451.75,
        "time_in_danger": 1.999, "time_in_emergency": 0.46, "control_time_mean": 2.579e-4, "control_time_p99": 4.4e-4}
INV = {"min_distance": 0.061, "collision": False, "first_contact_time": None, "control_time_mean": 1e-4,
       "control_time_p99": 2e-4}


def test_safety_table_dashes_what_a_controller_does_not_have_and_drops_what_none_has():
    text = safety_table({"hierarchical": HIER, "invariance controller": INV})
    header, _, hier, inv = text.splitlines()
    assert "max V_r [1/m]" in header and "1.49e+11" in hier and "149172336451" not in text
    assert "nan" not in text and "inf" not in text
    assert re.split(r"\s{2,}", inv) == ["invariance controller", "0.0610", "no", "-", "-", "-", "-", "100.0 / 200.0"]
    text = safety_table({"invariance controller": INV})
    assert "max V_r" not in text and "t danger" not in text and "first contact" not in text  # none has them
    assert text.splitlines()[0].split("  ")[0] == "controller"


def test_metrics_listing_aligns_keys():
    lines = metrics_listing({"a": 1.23456, "longer_key": float("nan")}).splitlines()
    assert lines == ["  a           1.2346", "  longer_key  -"]
