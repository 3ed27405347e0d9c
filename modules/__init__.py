"""Modular-robot modeling: module catalog, connection protocol, assembly, kinematics, dynamics,
URDF and Pinocchio export (chapter 3 of the thesis).

    >>> from modules import assemble
    >>> robot = assemble("00010-21114-00212-22214-00512-23112-00101")   # or assemble("modman6")
    >>> robot.dof
    6
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .assembly import assemble_codes, connection_transform
from .catalog import Catalog, default_catalog
from .config_paths import config_dirs, find_config, list_configs, shipped_configs
from .errors import (
    AssemblyError,
    ConfigNotFoundError,
    InvarianceError,
    ModuleDefinitionError,
    ProtocolError,
    RobotConfigError,
)
from .module import Module, load_module
from .protocol import ConnectionCode, format_chain, looks_like_code_chain, parse_chain, parse_name_chain
from .robot import Robot
from .robot_config import available_robots, base_pose_matrix, load_robot_spec, robot_config_path
from .serial import serial_robot
from .suggestions import did_you_mean
from .tree import JointTree

__all__ = [
    "assemble", "available_robots", "Catalog", "default_catalog", "Robot", "JointTree", "Module", "load_module",
    "parse_chain", "format_chain", "ConnectionCode", "InvarianceError", "ProtocolError", "AssemblyError",
    "ModuleDefinitionError", "RobotConfigError", "ConfigNotFoundError", "connection_transform",
    "config_dirs", "find_config", "list_configs", "shipped_configs",
]


def _codes(text: str, catalog: Catalog) -> list[ConnectionCode]:
    return parse_chain(text) if looks_like_code_chain(text) else parse_name_chain(text, catalog)


def _could_be_file_name(text: str) -> bool:
    """False when no file system could hold a file of that name (empty, NUL, a part over 255 bytes)."""
    if not text or "\x00" in text or len(text) > 4096:
        return False
    return all(len(part.encode("utf-8", "surrogatepass")) <= 255 for part in text.replace("\\", "/").split("/"))


def _robot_file(text: str) -> Path | None:
    """The robot file `text` names (a path ending in .yaml/.yml, or a name in robots/), or None."""
    if not _could_be_file_name(text):
        return None
    try:
        path = Path(text) if text.endswith((".yaml", ".yml")) else robot_config_path(text)
        return path if path is not None and path.is_file() else None
    except (OSError, ValueError):  # a name the file system refuses is not a file
        return None


def assemble(spec, *, catalog: Catalog | None = None, base_pose=None, name: str | None = None) -> Robot:
    """Assemble a robot.

    `spec` is one of: a chain of connection codes (``"00010-21114-...-00101"``); a chain of module
    names with optional ``:tree:offset_deg`` (``"Base-LargeA:1:180-LinkA-..."``); a list of chains
    for a tree robot (chains share their first modules); the name of a robot file in
    ``robots/`` of the configuration directories (``"modman6"``, ``"indy7"``, or the user's own from
    ``INVARIANCE_CONFIGS``, see :mod:`modules.config_paths`); or a path to such a YAML file.
    `base_pose` (4x4) places the base in the world.
    """
    catalog = catalog or default_catalog()
    pose = None if base_pose is None else np.asarray(base_pose, dtype=float)
    if isinstance(spec, (list, tuple)):
        chains = [_codes(s, catalog) for s in spec]
        return assemble_codes(chains, catalog, name=name or "", base_pose=pose)
    if not isinstance(spec, (str, Path)):
        raise TypeError(f"assemble() takes a chain, a list of chains or a robot name, not {type(spec).__name__}")
    text = str(spec).strip()
    path = _robot_file(text)
    if path is not None:
        cfg = load_robot_spec(path)
        pose = base_pose_matrix(cfg) if pose is None else pose
        robot_name = name or cfg.name
        if cfg.serial is not None:
            return serial_robot(cfg.serial, robot_name, pose)
        if cfg.chains is not None:
            texts = cfg.chains
        else:
            chain = cfg.chain or cfg.names
            assert chain is not None  # load_robot_spec requires exactly one of chain, chains, names, serial
            texts = [chain]
        return assemble_codes([_codes(t, catalog) for t in texts], catalog, name=robot_name, base_pose=pose,
                              description=cfg.description)
    if text.endswith((".yaml", ".yml")):
        raise RobotConfigError(f"{text}: no such robot file")
    if "-" not in text and not looks_like_code_chain(text) and text not in catalog.by_name:
        robots = available_robots()
        raise RobotConfigError(f"unknown robot {text!r}{did_you_mean(text, robots)} (not a chain and not a robot "
                               f"file in robots/ of the configuration directories; available: {', '.join(robots)})")
    return assemble_codes([_codes(text, catalog)], catalog, name=name or "", base_pose=pose)
