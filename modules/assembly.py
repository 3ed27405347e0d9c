"""Assembly of a robot from connection codes: automatic kinematic modeling (3.2.3)-(3.2.7) and the
link dynamic parameters of Algorithm 1.

For each placed module i the connection-dependent parameters (B^i, t^i, φ_i) give
* the module frame at q = 0: T_{0,i} = T_{0,i-1} T_{i-1,p_ch} T_{p_ch,p_pa}(φ) T_{i,p_pa}⁻¹ (3.2.6)-(3.2.7);
* its active joints, the joints on the paths from the parent-side link to the child ports (the
  activity matrix X_A of section 3.1); every other joint is inactive (braked) and rigid;
* the joint screws in the module frame, negated for joints traversed against their direction in
  the module file (a reversed connection), so that q keeps the encoder's meaning;
* Algorithm 1: the spatial inertia of every link frame is the sum of the links it carries rigidly:
  its own link, the links behind inactive joints (λ^i(l), from X_IA = X_I - X_A) and, for the last
  active joint of a module, the next module's links up to its first active joint (the Ad-transformed
  G_pa term).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import lie
from .catalog import Catalog, default_catalog
from .errors import AssemblyError, ProtocolError
from .module import Module
from .protocol import ConnectionCode, format_chain, parse_chain
from .robot import JointInfo, LinkInfo, ModuleInstance, Robot
from .tree import JointTree


def connection_transform(phi_deg: float) -> np.ndarray:
    """T_{p_ch^i, p_pa^{i+1}}(φ) of (3.2.7): facing ports (z opposite), x turned by φ."""
    c, s = np.cos(np.radians(phi_deg)), np.sin(np.radians(phi_deg))
    T = np.eye(4)
    T[:3, :3] = [[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]]
    return T


@dataclass
class _Node:
    module: Module
    parent: int | None
    parent_port: int | None  # port index of this module facing the parent
    parent_child_port: int | None  # port index of the parent module it hangs on
    offset_digit: int
    codes: list = field(default_factory=list)
    child_ports: list = field(default_factory=list)  # port indices, in order of first use
    tree_digits: list = field(default_factory=list)
    child_ports_for_next: int | None = None  # child port of the code last placed here (where the next one hangs)


def _where(code: ConnectionCode, position: int, total: int, chain_no: int, n_chains: int) -> str:
    chain = f" of chain {chain_no}" if n_chains > 1 else ""
    return f"connection code '{code}' at position {position} of {total}{chain}"


def _build_nodes(chains: list[list[ConnectionCode]], catalog: Catalog) -> list[_Node]:
    nodes: list[_Node] = []
    index: dict[tuple, int] = {}
    for c_no, codes in enumerate(chains, start=1):
        parent: int | None = None
        for pos, code in enumerate(codes, start=1):
            where = _where(code, pos, len(codes), c_no, len(chains))
            module = catalog.by_id.get(code.module_id)
            if module is None:
                raise ProtocolError(f"{where}: unknown module ID {code.module_id:03d} "
                                    f"(known: {', '.join(f'{i:03d}' for i in sorted(catalog.by_id))})")
            branch = module.branches.get(code.tree)
            if branch is None:
                raise ProtocolError(f"{where}: module {module.name} ({module.id:03d}) has no branch {code.tree} "
                                    f"(its tree digits: {', '.join(map(str, sorted(module.branches)))})")
            if pos == 1:
                if branch.parent is not None:
                    raise ProtocolError(f"{where}: a chain must start with a base module; {module.name} "
                                        f"({module.id:03d}) branch {code.tree} needs a parent")
                if code.offset_digit != 0:
                    raise ProtocolError(f"{where}: the base has no parent, its offset digit must be 0")
            else:
                if branch.parent is None:
                    raise ProtocolError(f"{where}: {module.name} ({module.id:03d}) branch {code.tree} has no "
                                        "parent port, so it can only be the first module (no base in the middle)")
                if code.offset_digit == 0:
                    raise ProtocolError(f"{where}: offset digit 0 means 'no parent'; use 1, 2, 4 or 8 "
                                        "(0°, 90°, 180°, 270°)")
            if pos < len(codes) and branch.child is None:
                raise ProtocolError(f"{where}: {module.name} ({module.id:03d}) ends a chain (branch {code.tree} "
                                    f"has no child port) but {len(codes) - pos} more module(s) follow")
            parent_child_port = None if parent is None else nodes[parent].child_ports_for_next
            key = (parent, parent_child_port, module.id, code.offset_digit, branch.parent)
            if key not in index:
                if pos == 1 and nodes:
                    base = format_chain([ConnectionCode(nodes[0].module.id, nodes[0].tree_digits[0], 0)])
                    raise ProtocolError(f"{where}: every chain of a tree robot must start with the same base ({base})")
                index[key] = len(nodes)
                nodes.append(_Node(module, parent, branch.parent, parent_child_port, code.offset_digit))
            k = index[key]
            node = nodes[k]
            if str(code) not in node.codes:
                node.codes.append(str(code))
            if code.tree not in node.tree_digits:
                node.tree_digits.append(code.tree)
            if branch.child is not None and branch.child not in node.child_ports:
                node.child_ports.append(branch.child)
            node.child_ports_for_next = branch.child
            parent = k
    return nodes


def assemble_codes(chains: list[list[ConnectionCode]], catalog: Catalog | None = None, name: str = "",
                   base_pose: np.ndarray | None = None, description: str = "") -> Robot:
    """Assemble a (tree) robot from one or more chains of connection codes."""
    catalog = catalog or default_catalog()
    if not chains or any(not c for c in chains):
        raise ProtocolError("an assembly needs at least one non-empty chain of connection codes")
    nodes = _build_nodes(chains, catalog)

    parents: list[int] = []
    homes: list[np.ndarray] = []
    screws: list[np.ndarray] = []
    joints: list[JointInfo] = []
    links: list[LinkInfo] = []
    frames: dict[str, tuple[int, np.ndarray]] = {}
    frame_home = [np.eye(4)]  # home pose of the link frame of joint j, stored at j + 1 (-1 -> base)
    instances: list[ModuleInstance] = []
    node_link_index: list[list[int]] = []  # robot link index of every module link
    node_attach: list[list[int]] = []
    base_inertia = np.zeros((6, 6))
    inertia_acc: list[np.ndarray] = []

    for k, node in enumerate(nodes):
        m = node.module
        label = f"m{k}_{m.name}"
        if node.parent is None:
            T_mod = np.eye(4)
            incoming_attach, incoming_link, phi = -1, -1, None
        else:
            pnode = nodes[node.parent]
            pm = pnode.module
            # set for every module after the first of its chain (the codes were checked in _build_nodes)
            assert node.parent_port is not None and node.parent_child_port is not None
            phi = {1: 0, 2: 90, 4: 180, 8: 270}[node.offset_digit]
            T_mod = (instances[node.parent].home @ pm.ports[node.parent_child_port].pose
                     @ connection_transform(phi) @ lie.inverse(m.ports[node.parent_port].pose))
            p_link = pm.ports[node.parent_child_port].link
            incoming_attach = node_attach[node.parent][p_link]
            incoming_link = node_link_index[node.parent][p_link]
        root = (m.ports[node.parent_port].link if node.parent_port is not None
                else m.branches[node.tree_digits[0]].root_link)

        # active joints: on the paths from the root link to the child ports (3.2.3)
        active: dict[int, int] = {}
        branch_list = []
        pp_name = m.ports[node.parent_port].name if node.parent_port is not None else None
        for pc in node.child_ports:
            path = m.link_path(root, m.ports[pc].link)
            for j, sign in path:
                active.setdefault(j, sign)
            branch_list.append((pp_name, *[m.joints[j].name for j, _ in path], m.ports[pc].name))
        if not node.child_ports:
            branch_list.append((pp_name, None))
        X_A = m.incidence.copy()
        for j in range(m.n_joints):
            if j not in active:
                X_A[:, j] = 0.0

        # walk the module tree from the root link; create robot joints for active joints
        # every entry of attach and link_idx is set by the walk (the module's links form a connected tree)
        attach = [-1] * m.n_links
        link_idx = [-1] * m.n_links
        joint_idx = [-1] * m.n_joints
        # (link, parent link, joint, sign); the root has no parent link, and no joint or sign (never read)
        order: list[tuple[int, int | None, int, int]] = [(root, None, -1, 0)]
        visited = {root}
        head = 0
        while head < len(order):
            l, _, _, _ = order[head]
            head += 1
            for j, other in m.adjacency[l]:
                if other not in visited:
                    visited.add(other)
                    order.append((other, l, j, +1 if m.joints[j].links[0] == l else -1))
        for l, pl, j, sign in order:
            joint_for_link: int | None = None
            if pl is None:
                attach[l] = incoming_attach
            elif j in active:
                lam = attach[pl]
                jid = len(joints)
                mj = m.joints[j]
                parents.append(lam)
                homes.append(lie.inverse(frame_home[lam + 1]) @ T_mod)
                screws.append(sign * mj.screw)
                inertia_acc.append(np.zeros((6, 6)))
                frame_home.append(T_mod)
                joints.append(JointInfo(f"{label}_{mj.name}", mj.type, mj.lower, mj.upper, mj.velocity_limit,
                                        mj.torque_limit, mj.gear_ratio, mj.rotor_inertia, mj.stiffness, label, mj.name))
                joint_idx[j] = jid
                attach[l] = jid
                joint_for_link = jid
            else:
                attach[l] = attach[pl]
            a = attach[l]
            offset = lie.inverse(frame_home[a + 1]) @ T_mod
            lk = m.links[l]
            G = lie.transform_inertia(lk.spatial_inertia, offset)  # Algorithm 1: lump into frame a
            if a < 0:
                base_inertia += G
            else:
                inertia_acc[a] += G
            if pl is None:
                parent_link, fixed = incoming_link, (f"{label}_connection" if node.parent is not None else None)
            else:
                parent_link = link_idx[pl]
                fixed = None if joint_for_link is not None else f"{label}_{m.joints[j].name}_inactive"
            link_idx[l] = len(links)
            links.append(LinkInfo(f"{label}_{lk.name}", parent_link, joint_for_link, fixed, a, offset, T_mod,
                                  lk.mass, lk.com, lk.inertia, lk.collisions, lk.visuals, m.material))
            frames[f"{label}_{lk.name}"] = (a, offset)
        for p in m.ports:
            a = attach[p.link]
            frames[f"{label}_{p.name}"] = (a, lie.inverse(frame_home[a + 1]) @ T_mod @ p.pose)
        node_attach.append(attach)
        node_link_index.append(link_idx)
        instances.append(ModuleInstance(label, m, tuple(node.codes), node.parent, pp_name,
                                        tuple(m.ports[pc].name for pc in node.child_ports), phi, T_mod,
                                        tuple(branch_list), X_A, tuple(joint_idx)))

    # tool frames: the end of every chain (end module's tool, or the last child port)
    tool_names = []
    leaves = [k for k in range(len(nodes)) if not any(n.parent == k for n in nodes)]
    for t_no, k in enumerate(leaves):
        node, m, label = nodes[k], nodes[k].module, instances[k].label
        if m.tool is not None:
            assert m.tool_link is not None  # set together with the tool (modules.module)
            a = node_attach[k][m.tool_link]
            X = lie.inverse(frame_home[a + 1]) @ instances[k].home @ m.tool
        elif node.child_ports:
            a, X = frames[f"{label}_{m.ports[node.child_ports[0]].name}"]
        else:
            continue
        tool_name = "tool" if t_no == 0 else f"tool_{t_no + 1}"
        frames[tool_name] = (a, X)
        tool_names.append(tool_name)
    for i in range(len(joints)):
        frames[f"link{i + 1}"] = (i, np.eye(4))
    if not joints:
        raise AssemblyError(f"assembly {format_chain(chains[0])!r} has no active joint")

    n = len(joints)
    tree = JointTree(
        parents=np.array(parents, dtype=int), home=np.array(homes), screws=np.array(screws),
        inertias=np.array(inertia_acc), base_pose=np.eye(4) if base_pose is None else np.asarray(base_pose, float),
        base_inertia=base_inertia, gear_ratios=np.array([j.gear_ratio for j in joints]),
        rotor_inertias=np.array([j.rotor_inertia for j in joints]),
        stiffness=np.array([j.stiffness for j in joints]),
    )
    assert tree.dof == n
    return Robot(name or format_chain(chains[0]), tree, tuple(joints), tuple(links), frames, tuple(instances),
                 tuple(format_chain(c) for c in chains), tuple(tool_names) or ("link%d" % n,), description)


def assemble_chain(chain: str, **kwargs) -> Robot:
    """Assemble a serial robot from one chain of connection codes (``00010-21114-...``, Fig. 3.4)."""
    return assemble_codes([parse_chain(chain)], **kwargs)
