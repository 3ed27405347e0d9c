"""Visual geometry of the URDF export: one material per module type, visual-only shapes that close the
gaps between links, collision geometry exactly the module and robot files' collision shapes."""
import xml.etree.ElementTree as ET

import numpy as np
import pybullet as p
import pytest

from modules import ModuleDefinitionError, RobotConfigError, assemble, available_robots, load_module
from modules.appearance import PALETTE, module_material
from modules.config_paths import find_config
from modules.urdf import DEFAULT_RGBA, urdf_visuals

WITH_GRIPPER = "00010-21114-00212-22214-00512-23112-00401"


def _links(robot):
    return {l.get("name"): l for l in ET.fromstring(robot.to_urdf()).findall("link")}


@pytest.mark.parametrize("chain, expected", [
    (WITH_GRIPPER, {"m0_Base": "base", "m1_LargeA": "joint_large", "m2_LinkA": "link", "m3_MedB": "joint_medium",
                    "m4_LinkB": "link", "m5_SmallA": "joint_small", "m6_Gripper": "tool"}),
    ("modman6", {"m0_Base": "base", "m1_LargeA": "joint_large", "m6_Dummy": "tool"}),
    ("modman_dual_arm", {"m1_Torso": "torso"}),
])
def test_every_module_type_has_its_material(chain, expected):
    robot = assemble(chain)
    seen = {}
    for name, el in _links(robot).items():
        for vis in el.findall("visual"):
            mat = vis.find("material")
            rgba = tuple(float(x) for x in mat.find("color").get("rgba").split())
            assert rgba == pytest.approx(PALETTE[mat.get("name")], abs=1e-6)
            seen.setdefault("_".join(name.split("_")[:2]), set()).add(mat.get("name"))
    for module, material in expected.items():
        assert seen[module] == {material}, module


def test_module_material_rule():
    assert [module_material("joint", i) for i in (211, 222, 231, 412, 421, 432, 111)] == \
        ["joint_large", "joint_medium", "joint_small", "joint_large", "joint_medium", "joint_small", "joint_large"]
    assert [module_material(k, 0) for k in ("base", "link", "end", "gripper", "torso")] == \
        ["base", "link", "tool", "tool", "torso"]


def test_serial_robot_materials():
    robot = assemble("indy7")
    mats = {name: {v.find("material").get("name") for v in el.findall("visual")} for name, el in _links(robot).items()
            if el.findall("visual")}
    assert mats["link0"] == {"base"}
    assert mats["link2"] == {"link", "joint_large"}  # its tube and the housing of joint 1
    assert mats["link3"] == {"link", "joint_medium"}
    assert mats["link6"] == {"tool", "joint_small"}  # the tool's link


@pytest.mark.parametrize("name", available_robots() + [WITH_GRIPPER])
def test_collision_geometry_is_the_files_collision_shapes(name):
    """Visual-only shapes never become collision shapes: distances and metrics cannot depend on them."""
    robot = assemble(name)
    links = _links(robot)
    for link in robot.links:
        el = links[link.name]
        cols, vis = el.findall("collision"), el.findall("visual")
        assert len(cols) == len(link.collisions)
        assert len(vis) == len(link.collisions) + len(link.visuals)
        for c, v in zip(cols, vis):  # each collision shape is drawn as itself
            assert _xml(c.find("origin")) == _xml(v.find("origin"))
            assert _xml(c.find("geometry")) == _xml(v.find("geometry"))
            assert c.find("material") is None


def _xml(el):
    return el.tag, el.attrib, [_xml(x) for x in el]


def _max_gap(urdf_text, robot, qs, tmp_path, use_visuals):
    """Over the configurations qs: the largest distance, at any joint, between the shapes on its two sides."""
    root = ET.fromstring(urdf_text)
    if use_visuals:  # collide the visual shapes instead (a copy for the measurement only)
        for link in root.findall("link"):
            for c in link.findall("collision"):
                link.remove(c)
            for v in link.findall("visual"):
                c = ET.SubElement(link, "collision")
                for x in v:
                    if x.tag != "material":
                        c.append(x)
    path = tmp_path / "gaps.urdf"
    path.write_text(ET.tostring(root, encoding="unicode"))
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(path), useFixedBase=True, physicsClientId=cid)
        n = p.getNumJoints(body, physicsClientId=cid)
        parent = {i: p.getJointInfo(body, i, physicsClientId=cid)[16] for i in range(n)}
        movable = [i for i in range(n) if p.getJointInfo(body, i, physicsClientId=cid)[2] != p.JOINT_FIXED]
        shaped = {i for i in range(-1, n) if p.getCollisionShapeData(body, i, physicsClientId=cid)}

        def below(i):
            out = {i}
            for k in range(n):
                a = parent[k]
                while a != -1:
                    if a == i:
                        out.add(k)
                        break
                    a = parent[a]
            return out

        worst = 0.0
        for q in qs:
            for j, x in zip(movable, q):
                p.resetJointState(body, j, x, physicsClientId=cid)
            for j in range(n):
                down = below(j) & shaped
                up = shaped - below(j)
                if not down or not up:
                    continue
                d = min((min((c[8] for c in p.getClosestPoints(body, body, 0.2, linkIndexA=a, linkIndexB=b,
                                                               physicsClientId=cid)), default=0.2)
                         for a in up for b in down))
                worst = max(worst, d)
        return worst
    finally:
        p.disconnect(cid)


@pytest.mark.parametrize("name", ["indy7", "modman6", "modman_dual_arm"])
def test_no_gaps_between_links(name, tmp_path):
    robot = assemble(name)
    rng = np.random.default_rng(1)
    qs = [np.zeros(robot.dof)] + [rng.uniform(robot.lower_limits, robot.upper_limits) for _ in range(3)]
    assert _max_gap(robot.to_urdf(), robot, qs, tmp_path, use_visuals=True) < 1e-6


def test_the_gap_check_sees_the_collision_gaps(tmp_path):
    """The check above can fail: Indy7's collision segments alone leave gaps (31 mm at q = 0)."""
    robot = assemble("indy7")
    gap = _max_gap(robot.to_urdf(), robot, [np.zeros(robot.dof)], tmp_path, use_visuals=False)
    assert gap == pytest.approx(0.031, abs=1e-3)


def test_pybullet_draws_the_materials(tmp_path):
    robot = assemble(WITH_GRIPPER)
    path = tmp_path / "r.urdf"
    robot.to_urdf(path)
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(path), useFixedBase=True, physicsClientId=cid)
        names = {p.getJointInfo(body, j, physicsClientId=cid)[0]: p.getJointInfo(body, j, physicsClientId=cid)[12]
                 .decode() for j in range(p.getNumJoints(body, physicsClientId=cid))}
        names[-1] = p.getBodyInfo(body, physicsClientId=cid)[0].decode()
        colors = {names[v[1]]: tuple(v[7]) for v in p.getVisualShapeData(body, physicsClientId=cid)}
    finally:
        p.disconnect(cid)
    assert colors["m1_LargeA_l1"] == pytest.approx(PALETTE["joint_large"], abs=1e-6)
    assert colors["m2_LinkA_l0"] == pytest.approx(PALETTE["link"], abs=1e-6)
    assert colors["m6_Gripper_body"] == pytest.approx(PALETTE["tool"], abs=1e-6)


def test_urdf_visuals_reads_the_export_back():
    robot = assemble("indy7")
    visuals = urdf_visuals(robot.to_urdf())
    assert len(visuals) == sum(len(l.collisions) + len(l.visuals) for l in robot.links)
    housing = [v for v in visuals if v.link == "link3" and v.material == "joint_medium"]
    assert len(housing) == 1 and housing[0].shape == "cylinder"
    assert housing[0].size == pytest.approx((0.068, 0.2555))
    assert housing[0].rgba == PALETTE["joint_medium"]


def test_urdf_visuals_of_a_foreign_urdf():
    text = """<robot name="r"><material name="red"><color rgba="1 0 0 1"/></material>
      <link name="a"><visual><origin xyz="0 0 0.5"/><geometry><box size="1 2 3"/></geometry>
        <material name="red"/></visual>
        <visual><geometry><sphere radius="0.1"/></geometry></visual></link></robot>"""
    box, sphere = urdf_visuals(text)
    assert box.shape == "box" and box.size == (1, 2, 3) and box.rgba == (1, 0, 0, 1)
    assert box.origin[2, 3] == 0.5
    assert sphere.rgba == DEFAULT_RGBA and sphere.size == (0.1,)


def test_unknown_material_is_refused_with_its_line(tmp_path):
    text = find_config("modules", "LinkA").read_text().replace("kind: link\n", "kind: link\nmaterial: purple\n")
    path = tmp_path / "Purple.yaml"
    path.write_text(text)
    line = next(i for i, s in enumerate(text.splitlines(), 1) if s.startswith("material:"))
    with pytest.raises(ModuleDefinitionError, match=rf"Purple.yaml:{line}: field 'material'"):
        load_module(path)


def test_module_material_override_and_visual_only_shape(tmp_path):
    text = find_config("modules", "LinkA").read_text().replace("kind: link\n", "kind: link\nmaterial: tool\n")
    text = text.replace("    collision:\n", "    visual:\n      - {shape: sphere, radius: 0.06, xyz: [0, 0, 0.3], "
                        "material: joint_small}\n    collision:\n", 1)
    path = tmp_path / "LinkT.yaml"
    path.write_text(text)
    m = load_module(path)
    assert m.material == "tool"
    assert len(m.links[0].visuals) == 1 and m.links[0].visuals[0].material == "joint_small"
    assert len(m.links[0].collisions) == 1


def test_serial_visual_with_unknown_material_is_refused(tmp_path):
    text = find_config("robots", "indy7").read_text().replace("material: joint_medium", "material: gold")
    path = tmp_path / "indy_gold.yaml"
    path.write_text(text)
    with pytest.raises(RobotConfigError, match="material"):
        assemble(str(path))
