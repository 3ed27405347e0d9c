"""The connection protocol of Fig. 3.4: one five-digit code per module.

    code = III T O      e.g. 21114 = module 211 (LargeA), tree (branch) digit 1, offset digit 4

* ``III``: module ID, three digits (000 Base, 001 Dummy, 002 LinkA, 003 Torso, 004 Gripper,
  005 LinkB, 111 1-dof, 2ST 2-dof of size S (1 large, 2 medium, 3 small) and type T (1 A, 2 B),
  4ST the same 2-dof modules without their axis offset).
* ``T``: tree (branch) digit: which of the module's branches B^i (3.2.3) is used, i.e. which port
  faces the parent and which the child (``branches`` in the module file; for the two-port modules
  1 = input -> output, 2 = reversed).
* ``O``: offset angle φ_i of the connection to the parent module, one-hot in 90° steps:
  1 = 0°, 2 = 90°, 4 = 180°, 8 = 270°; 0 = no parent (only the base, at position 1).

A chain is the codes of the modules from the base to an end module joined by ``-``; a tree robot
is a list of such chains that share their first modules (e.g. both arms of a dual arm start with
the same Base and Torso). Names work too: ``Base-LargeA:1:180-LinkA`` with ``Name[:tree[:deg]]``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from .errors import ProtocolError
from .suggestions import did_you_mean

OFFSET_DIGIT_TO_DEG = {1: 0, 2: 90, 4: 180, 8: 270}
DEG_TO_OFFSET_DIGIT = {v: k for k, v in OFFSET_DIGIT_TO_DEG.items()}
DIGITS = "0123456789"  # only ASCII digits count (str.isdigit, int() and \d accept other scripts too)
_CODE = re.compile(r"^[0-9]{5}$")
_DEGREES = re.compile(r"^[-+]?[0-9]{1,6}$")


def is_ascii_digit(c: str) -> bool:
    """True for one of the characters 0-9 (and nothing else: not '٣', not '²')."""
    return len(c) == 1 and c in DIGITS


@dataclass(frozen=True)
class ConnectionCode:
    """One five-digit connection code III T O of Fig. 3.4: module ID, tree digit, offset digit."""

    module_id: int
    tree: int
    offset_digit: int  # 0 (no parent) or 1, 2, 4, 8

    @property
    def offset_deg(self) -> int | None:
        """The offset angle φ_i [deg] of the offset digit, None for 0 (no parent)."""
        return OFFSET_DIGIT_TO_DEG.get(self.offset_digit)

    def __str__(self) -> str:
        return f"{self.module_id:03d}{self.tree}{self.offset_digit}"


def _where(position: int, total: int, code: str) -> str:
    return f"connection code {code!r} at position {position} of {total}"


def parse_code(code: str, position: int = 1, total: int = 1) -> ConnectionCode:
    """Parse one five-digit code; `position` (1-based) only serves the error message."""
    if not _CODE.fullmatch(code):
        bad = next((c for c in code if not is_ascii_digit(c)), None)
        why = f"non-digit character {bad!r}" if bad is not None else f"{len(code)} digits"
        raise ProtocolError(f"{_where(position, total, code)}: a code is five digits (IIITO), got {why}")
    offset = int(code[4])
    if offset not in OFFSET_DIGIT_TO_DEG and offset != 0:
        raise ProtocolError(f"{_where(position, total, code)}: offset digit {code[4]!r} is not one of "
                            "0 (no parent), 1 (0°), 2 (90°), 4 (180°), 8 (270°)")
    return ConnectionCode(int(code[:3]), int(code[3]), offset)


def parse_chain(chain: str) -> list[ConnectionCode]:
    """Parse ``00010-21114-...`` into codes. Validation against the catalog happens at assembly."""
    tokens = [t.strip() for t in chain.strip().split("-")]
    if not chain.strip() or any(t == "" for t in tokens):
        raise ProtocolError(f"chain {chain!r}: empty code (codes are joined by single '-')")
    return [parse_code(t, k + 1, len(tokens)) for k, t in enumerate(tokens)]


def format_chain(codes: list[ConnectionCode]) -> str:
    """The text form of a chain: the codes joined by ``-``."""
    return "-".join(str(c) for c in codes)


def looks_like_code_chain(text: str) -> bool:
    """True when the text is meant as codes: every non-empty token starts with a digit, of any
    script (so that ``²1114`` is refused as a code naming its digit; only 0-9 parse)."""
    tokens = [t.strip() for t in text.split("-") if t.strip()]
    return bool(tokens) and all(t[0].isdigit() or t[0].isnumeric() for t in tokens)


def parse_name_chain(chain: str, catalog, default_tree: int | None = None) -> list[ConnectionCode]:
    """``Base-LargeA:1:180-LinkA-...``: module names with optional ``:tree`` and ``:offset_deg``.

    Defaults: the tree digit 1 when the module has it (else its only digit), offset 0° (none for the
    first module).
    """
    tokens = [t.strip() for t in chain.strip().split("-")]
    codes = []
    for k, token in enumerate(tokens):
        where = f"module {token!r} at position {k + 1} of {len(tokens)}"
        parts = token.split(":")
        if not parts[0] or len(parts) > 3:
            raise ProtocolError(f"{where}: expected Name[:tree[:offset_deg]]")
        try:
            module = catalog.by_name[parts[0]]
        except KeyError:
            raise ProtocolError(f"{where}: unknown module name {parts[0]!r}{did_you_mean(parts[0], catalog.by_name)} "
                                f"(known: {', '.join(sorted(catalog.by_name))})") from None
        if len(parts) > 1 and parts[1] != "":
            if len(parts[1]) != 1 or not is_ascii_digit(parts[1]):
                raise ProtocolError(f"{where}: tree {parts[1]!r} is not one digit (0-9)")
            tree = int(parts[1])
        elif default_tree is not None and default_tree in module.branches:
            tree = default_tree
        else:
            tree = 1 if 1 in module.branches else min(module.branches)
        if k == 0:
            if len(parts) > 2 and parts[2] not in ("", "0"):
                raise ProtocolError(f"{where}: the first module has no parent, so no offset angle")
            offset = 0
        else:
            deg = parts[2] if len(parts) > 2 and parts[2] != "" else "0"
            try:
                if not _DEGREES.fullmatch(deg):
                    raise ValueError(deg)
                offset = DEG_TO_OFFSET_DIGIT[int(deg) % 360]
            except (ValueError, KeyError):
                raise ProtocolError(f"{where}: offset {deg!r} is not one of 0, 90, 180, 270 degrees") from None
        codes.append(ConnectionCode(module.id, tree, offset))
    return codes
