import json

import numpy as np

from sim.cli import main

THESIS = "00010-21114-00212-22214-00512-23112-00101"


def test_assemble_prints_joint_table_and_tool_pose(capsys):
    assert main(["assemble", THESIS]) == 0
    out = capsys.readouterr().out
    assert "joints: 6" in out and "m1_LargeA_j1" in out and "tool pose at q = 0" in out


def test_assemble_json_and_urdf(capsys, tmp_path):
    urdf = tmp_path / "arm.urdf"
    assert main(["assemble", "indy7", "--json", "--urdf", str(urdf)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["dof"] == 6 and len(data["joints"]) == 6
    assert np.allclose(np.array(data["tool_pose"])[:3, 3], [0.0, -0.1865, 1.3275])
    assert urdf.read_text().startswith("<?xml")


def test_assemble_bad_chain_exits_2_with_message(capsys):
    assert main(["assemble", "00010-21194-00101"]) == 2
    err = capsys.readouterr().err
    assert "'21194' at position 2 of 3" in err
