"""A hardware module (the generalized module of Fig. 3.2-3.3) as plain frozen data, and its loader.

``load_module(path)`` validates a YAML file against :mod:`modules.module_schema` and then checks the
physics and the topology: the links (vertices) and joints (edges) of the incidence matrix X_I
(3.1.1) form a tree, every port sits on a link, inertias are physical (positive definite, triangle
inequality of the principal moments), screw axes are unit vectors. Any failure raises
:class:`~modules.errors.ModuleDefinitionError` naming the file, the line, the field and the value.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from . import lie
from .appearance import module_material
from .errors import ModuleDefinitionError
from .module_schema import ModuleSpec
from .yaml_lines import LocatedYaml

UNIT_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Collision:
    """A shape of a link: cylinder (along local z), box or sphere, posed in the module frame. A link's
    collision shapes are collided with and drawn; its visual-only shapes (``Link.visuals``) only
    drawn, with ``material`` (a :mod:`modules.appearance` palette entry; None: the module's)."""

    shape: str  # cylinder (along local z) | box | sphere
    pose: np.ndarray  # 4x4 in the module frame
    radius: float | None = None
    length: float | None = None
    size: tuple[float, float, float] | None = None
    material: str | None = None


@dataclass(frozen=True)
class Link:
    """A rigid link of a module: mass, COM and inertia about the COM, in the module frame."""

    name: str
    mass: float
    com: np.ndarray  # (3,) module frame
    inertia: np.ndarray  # (3, 3) about the COM, module-frame axes
    collisions: tuple[Collision, ...] = ()
    visuals: tuple[Collision, ...] = ()  # drawn only (URDF <visual> without <collision>)

    @property
    def spatial_inertia(self) -> np.ndarray:
        """G of the link in the module frame, (ω, v) ordering."""
        return lie.spatial_inertia(self.mass, self.com, self.inertia)


@dataclass(frozen=True)
class Joint:
    """A joint of a module (an edge of X_I (3.1.1)): unit screw in the module frame, limits, drive data."""

    name: str
    type: str  # revolute | prismatic
    screw: np.ndarray  # (6,) unit screw (ω, v) in the module frame; moves links[1] relative to links[0]
    links: tuple[int, int]  # (lower, higher) link index, from the incidence matrix column
    lower: float  # rad or m
    upper: float
    velocity_limit: float  # rad/s or m/s
    torque_limit: float
    gear_ratio: float
    rotor_inertia: float
    stiffness: float  # inf if rigid


@dataclass(frozen=True)
class Port:
    """A connection port T_{i,p} of a module: the link it sits on and its pose in the module frame."""

    name: str
    link: int
    pose: np.ndarray  # T_{i,p}: 4x4 in the module frame


@dataclass(frozen=True)
class Branch:
    """Ports of one tree digit; the joints in between follow from the incidence matrix (3.2.3)."""

    digit: int
    parent: int | None  # port index
    child: int | None  # port index
    root_link: int  # link fixed to the parent side (link of the parent port, or of the world)


@dataclass(frozen=True)
class Module:
    """A generalized module (Fig. 3.2-3.3): links, joints, ports, incidence matrix X_I (3.1.1), branches."""

    name: str
    id: int
    kind: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    ports: tuple[Port, ...]
    incidence: np.ndarray  # X_I, (N_L, N_J) of 0/1
    branches: dict  # digit -> Branch
    tool: np.ndarray | None  # T_{i,e}, for end modules
    tool_link: int | None
    description: str = ""
    sources: dict | None = None
    path: str = "<memory>"
    material: str = "link"  # the palette entry of its visuals (modules.appearance)

    @property
    def n_links(self) -> int:
        """N_L, the number of links."""
        return len(self.links)

    @property
    def n_joints(self) -> int:
        """N_J, the number of joints."""
        return len(self.joints)

    def port_index(self, name: str) -> int:
        """Index of the port called ``name`` (KeyError naming the ports if there is none)."""
        for k, p in enumerate(self.ports):
            if p.name == name:
                return k
        raise KeyError(f"module {self.name} has no port {name!r} (ports: {[p.name for p in self.ports]})")

    @property
    def mass(self) -> float:
        """Total mass of the module's links [kg]."""
        return float(sum(link.mass for link in self.links))

    @cached_property
    def adjacency(self) -> list[list[tuple[int, int]]]:
        """For each link, the (joint, other link) pairs incident on it."""
        adj: list[list[tuple[int, int]]] = [[] for _ in self.links]
        for j, joint in enumerate(self.joints):
            a, b = joint.links
            adj[a].append((j, b))
            adj[b].append((j, a))
        return adj

    def link_path(self, from_link: int, to_link: int) -> list[tuple[int, int]]:
        """(joint, sign) pairs along the unique tree path between two links; sign = +1 when the joint
        is traversed from its lower to its higher link (screw as given), -1 when reversed."""
        prev: dict[int, tuple[int, int] | None] = {from_link: None}
        stack = [from_link]
        while stack:
            link = stack.pop()
            for j, other in self.adjacency[link]:
                if other not in prev:
                    prev[other] = (j, link)
                    stack.append(other)
        out = []
        link = to_link
        while (step := prev[link]) is not None:
            j, parent = step
            out.append((j, +1 if self.joints[j].links[0] == parent else -1))
            link = parent
        return out[::-1]


def _fail(doc: LocatedYaml, loc: tuple, message: str, value=None) -> ModuleDefinitionError:
    shown = "" if value is None else f" (value: {value!r})"
    return ModuleDefinitionError(f"{doc.where(loc)}: {message}{shown}")


def load_module(path: str | Path) -> Module:
    """Load and validate one module file."""
    doc = LocatedYaml.from_file(path)
    return module_from_yaml(doc)


def module_from_yaml(doc: LocatedYaml) -> Module:
    """The validated :class:`Module` of a parsed module file (errors name file, line and field)."""
    if not isinstance(doc.data, dict):
        raise _fail(doc, (), "a module file must be a mapping", type(doc.data).__name__)
    try:
        spec = ModuleSpec.model_validate(doc.data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(err["loc"])
        raise _fail(doc, loc, err["msg"], err.get("input")) from None
    return _build(spec, doc)


def inertia_problem(mass: float, I: np.ndarray) -> tuple[str, list | None] | None:
    """Why a rotational inertia about the COM is not physical (message, shown value), or None."""
    if not np.all(np.isfinite(I)) or not np.isfinite(mass):
        return "inertia must be finite", None
    if not np.allclose(I, I.T):
        return "inertia must be symmetric", None
    if mass == 0.0:
        if np.any(I != 0.0):
            return "a massless link must have zero inertia", None
        return None
    principal = np.linalg.eigvalsh(I)
    if principal[0] <= 0.0:
        return "inertia is not positive definite: principal moments", principal.round(9).tolist()
    a, b, c = principal
    if a + b < c * (1.0 - 1e-9):
        return "principal moments violate the triangle inequality I1 + I2 >= I3", principal.round(9).tolist()
    return None


def _check_inertia(doc, loc, mass: float, I: np.ndarray) -> None:
    problem = inertia_problem(mass, I)
    if problem is not None:
        raise _fail(doc, loc, problem[0], problem[1])


def _build(spec: ModuleSpec, doc: LocatedYaml) -> Module:
    link_index = {}
    for k, l in enumerate(spec.links):
        if l.name in link_index:
            raise _fail(doc, ("links", k, "name"), "duplicate link name", l.name)
        link_index[l.name] = k
    links = []
    for k, l in enumerate(spec.links):
        ixx, iyy, izz, ixy, iyz, ixz = l.inertia
        I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)
        _check_inertia(doc, ("links", k, "inertia"), l.mass, I)
        shapes: dict[str, list[Collision]] = {"collision": [], "visual": []}
        for key, specs in (("collision", l.collision), ("visual", l.visual)):
            for c_i, c in enumerate(specs):
                need = {"cylinder": ("radius", "length"), "sphere": ("radius",), "box": ("size",)}[c.shape]
                for field_name in need:
                    if getattr(c, field_name) is None:
                        raise _fail(doc, ("links", k, key, c_i), f"a {c.shape} needs '{field_name}'")
                shapes[key].append(Collision(c.shape, lie.pose(c.xyz, np.radians(c.rpy_deg)), c.radius, c.length,
                                             c.size, getattr(c, "material", None)))
        links.append(Link(l.name, float(l.mass), np.array(l.com, float), I, tuple(shapes["collision"]),
                          tuple(shapes["visual"])))

    n_l, n_j = len(spec.links), len(spec.joints)
    X = np.array(spec.incidence, dtype=float) if n_j else np.zeros((n_l, 0))
    if X.ndim != 2 or X.shape != (n_l, n_j):
        raise _fail(doc, ("incidence",), f"incidence matrix must be N_L x N_J = {n_l} x {n_j} "
                    f"(rows: links, columns: joints)", spec.incidence)
    if not np.all((X == 0) | (X == 1)):
        raise _fail(doc, ("incidence",), "incidence entries must be 0 or 1", spec.incidence)
    joint_names: set[str] = set()
    for j, js in enumerate(spec.joints):
        if js.name in joint_names:
            raise _fail(doc, ("joints", j, "name"), "duplicate joint name", js.name)
        joint_names.add(js.name)
    joints = []
    for j, js in enumerate(spec.joints):
        col = np.flatnonzero(X[:, j])
        if len(col) != 2:
            raise _fail(doc, ("incidence",), f"column {j} (joint {js.name!r}) must join exactly two links, "
                        f"found {len(col)}", X[:, j].astype(int).tolist())
        axis = np.array(js.axis, float)
        if abs(np.linalg.norm(axis) - 1.0) > UNIT_TOLERANCE:
            raise _fail(doc, ("joints", j, "axis"), "joint axis must be a unit vector", list(js.axis))
        if js.type == "revolute":
            screw = np.concatenate([axis, -np.cross(axis, np.array(js.point, float))])
            lim, lim_key = js.limits_deg, "limits_deg"
            lower, upper = (np.radians(lim) if lim is not None else (-np.pi, np.pi))
            vel = np.radians(js.velocity_limit_deg_s) if js.velocity_limit_deg_s else np.inf
        else:
            screw = np.concatenate([np.zeros(3), axis])
            lim, lim_key = js.limits_m, "limits_m"
            lower, upper = lim if lim is not None else (-np.inf, np.inf)
            vel = js.velocity_limit_m_s or np.inf
        if lim is not None and not lim[0] < lim[1]:
            raise _fail(doc, ("joints", j, lim_key), "lower limit must be below upper limit", list(lim))
        joints.append(Joint(js.name, js.type, screw, (int(col[0]), int(col[1])), float(lower), float(upper),
                            float(vel), float(js.torque_limit), float(js.gear_ratio), float(js.rotor_inertia),
                            float(js.stiffness) if js.stiffness else float("inf")))
    if n_j != n_l - 1:
        raise _fail(doc, ("incidence",), f"links and joints must form a tree: N_J = N_L - 1 is required, "
                    f"got N_L = {n_l}, N_J = {n_j}")
    # connectivity (a graph with N_L - 1 edges is a tree iff connected)
    seen, stack = {0}, [0]
    while stack:
        v = stack.pop()
        for j in range(n_j):
            if X[v, j]:
                for w in np.flatnonzero(X[:, j]):
                    if w not in seen:
                        seen.add(int(w))
                        stack.append(int(w))
    if len(seen) != n_l:
        lonely = [spec.links[k].name for k in range(n_l) if k not in seen]
        raise _fail(doc, ("incidence",), "links and joints must form a tree: links not connected to "
                    f"link {spec.links[0].name!r}", lonely)

    ports = []
    port_index = {}
    for k, p in enumerate(spec.ports):
        if p.link not in link_index:
            raise _fail(doc, ("ports", k, "link"), "port must sit on a link of this module", p.link)
        if p.name in port_index:
            raise _fail(doc, ("ports", k, "name"), "duplicate port name", p.name)
        port_index[p.name] = k
        ports.append(Port(p.name, link_index[p.link], lie.pose(p.xyz, np.radians(p.rpy_deg))))

    branches = {}
    for digit, b in spec.branches.items():
        loc = ("branches", str(digit))
        if not 0 <= digit <= 9:
            raise _fail(doc, loc, "a tree (branch) ID is one digit 0-9", digit)
        for role in ("parent", "child"):
            name = getattr(b, role)
            if name is not None and name not in port_index:
                raise _fail(doc, loc + (role,), "unknown port", name)
        if b.parent is not None and b.parent == b.child:
            raise _fail(doc, loc, "parent and child port must differ", b.parent)
        if b.root_link is not None and b.root_link not in link_index:
            raise _fail(doc, loc + ("root_link",), "unknown link", b.root_link)
        parent = port_index[b.parent] if b.parent is not None else None
        child = port_index[b.child] if b.child is not None else None
        # root_link, when given, was checked above to name a link
        root = ports[parent].link if parent is not None else (
            link_index[b.root_link] if b.root_link is not None else 0)
        branches[int(digit)] = Branch(int(digit), parent, child, root)

    tool = tool_link = None
    if spec.tool is not None:
        if spec.tool.link not in link_index:
            raise _fail(doc, ("tool", "link"), "tool must sit on a link of this module", spec.tool.link)
        tool_link = link_index[spec.tool.link]
        tool = lie.pose(spec.tool.xyz, np.radians(spec.tool.rpy_deg))
    material = spec.material or module_material(spec.kind, spec.id)
    return Module(spec.name, spec.id, spec.kind, tuple(links), tuple(joints), tuple(ports), X, branches,
                  tool, tool_link, spec.description, dict(spec.sources), doc.path, material)

