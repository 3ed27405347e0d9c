"""YAML loading that remembers the line of every key, so errors can name file, line and field."""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from .errors import YamlSyntaxError

# YAML 1.1 (PyYAML) reads ``1e-5`` (no dot) as a string; YAML 1.2 and every user mean a float.
_FLOAT_12 = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X)


class StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (PyYAML keeps the last silently)
    and reads ``1e-5`` as a float (YAML 1.2)."""

    def construct_mapping(self, node, deep=False):
        """The mapping of `node`; a duplicate key raises a :class:`yaml.constructor.ConstructorError`
        marked at the duplicate."""
        if isinstance(node, yaml.MappingNode):
            self.flatten_mapping(node)
            seen: dict = {}
            for key_node, _ in node.value:
                try:
                    key = self.construct_object(key_node, deep=True)
                    hash(key)
                except TypeError:  # unhashable: the base class reports it
                    continue
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r} (first given on line {seen[key]})", key_node.start_mark)
                seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))


try:  # libyaml's composer (C) for the nodes; the Python one gives the errors (their texts are pinned)
    class _CComposer(yaml.cyaml.CParser, yaml.resolver.Resolver):
        """Nodes with StrictLoader's tags (its resolvers, YAML 1.2 floats) from libyaml's parser."""

        yaml_implicit_resolvers = StrictLoader.yaml_implicit_resolvers

        def __init__(self, stream):
            yaml.cyaml.CParser.__init__(self, stream)
            yaml.resolver.Resolver.__init__(self)
except AttributeError:  # PyYAML without libyaml
    _CComposer = None  # type: ignore[assignment,misc]


def _compose_and_load(text: str) -> tuple[Any, Any]:
    """(root node, plain data) of a YAML text: composed once (by libyaml when present; on any error
    once more by PyYAML's composer, whose error is the one raised), constructed by :class:`StrictLoader`."""
    node = None
    if _CComposer is not None:
        try:
            c = _CComposer(text)
            try:
                node = c.get_single_node()
            finally:
                c.dispose()
        except Exception:  # noqa: BLE001 - redone below by the Python composer for its message
            node = None
        else:
            return node, (StrictLoader("").construct_document(node) if node is not None else None)
    loader = StrictLoader(text)
    try:
        node = loader.get_single_node()
        return node, (loader.construct_document(node) if node is not None else None)
    finally:
        loader.dispose()


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def yaml_error(exc: yaml.YAMLError, path: str) -> YamlSyntaxError:
    """A one-line :class:`YamlSyntaxError` ``file:line: invalid YAML: ...`` from PyYAML's error."""
    mark = getattr(exc, "problem_mark", None)
    line = f":{mark.line + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None)
    if problem and str(problem).startswith("duplicate key"):
        return YamlSyntaxError(f"{path}{line}: {problem}")
    context = getattr(exc, "context", None)
    text = f"{problem}" + (f" ({context})" if context else "") if problem else str(exc)
    return YamlSyntaxError(f"{path}{line}: invalid YAML: {_one_line(text)}")


def load_yaml_text(text: str, path: str = "<string>") -> Any:
    """Plain data of a YAML text with :class:`StrictLoader` (errors: :func:`yaml_error`)."""
    try:
        return yaml.load(text, Loader=StrictLoader)
    except yaml.YAMLError as exc:
        raise yaml_error(exc, path) from None
    except RecursionError:
        raise YamlSyntaxError(f"{path}: YAML nested too deeply") from None


class LocatedYaml:
    """Parsed YAML plus a map from a key path, e.g. ``("joints", 0, "axis")``, to its 1-based line."""

    def __init__(self, text: str, path: str | Path = "<string>"):
        self.path = str(path)
        try:
            node, self.data = _compose_and_load(text)
        except yaml.YAMLError as exc:  # syntax error or duplicate key: yaml's own mark has the line
            raise yaml_error(exc, self.path) from None
        except RecursionError:
            raise YamlSyntaxError(f"{self.path}: YAML nested too deeply") from None
        self._lines: dict[tuple, int] = {}
        if node is not None:
            self._index(node, ())

    @classmethod
    def from_file(cls, path: str | Path) -> "LocatedYaml":
        """The parsed YAML file at ``path``, with the line of every key."""
        try:
            text = Path(path).read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise YamlSyntaxError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
        return cls(text, path)

    def _index(self, node: yaml.Node, prefix: tuple) -> None:
        self._lines[prefix] = node.start_mark.line + 1
        if isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                key = key_node.value
                try:  # keys like `1:` are ints in the parsed data
                    key = yaml.load(key_node.value, Loader=StrictLoader) if key_node.tag.endswith(":int") else key
                except yaml.YAMLError:
                    pass
                self._lines[prefix + (key,)] = key_node.start_mark.line + 1
                self._index_child(value_node, prefix + (key,))
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                self._index_child(item, prefix + (i,))

    def _index_child(self, node: yaml.Node, prefix: tuple) -> None:
        line_of_key = self._lines.get(prefix)
        self._index(node, prefix)
        if line_of_key is not None and not isinstance(node, yaml.ScalarNode):
            self._lines[prefix] = line_of_key

    def line(self, loc: tuple) -> int | None:
        """Line of the longest prefix of `loc` that is known (string/int keys are both tried)."""
        loc = tuple(loc)
        for n in range(len(loc), -1, -1):
            key = loc[:n]
            if key in self._lines:
                return self._lines[key]
            for alt in (tuple(str(k) for k in key),
                        tuple(int(k) if isinstance(k, str) and k.isascii() and k.isdigit() else k for k in key)):
                if alt in self._lines:
                    return self._lines[alt]
        return None

    def where(self, loc: tuple) -> str:
        """``file:line: field 'joints[0].axis'`` for an error message."""
        line = self.line(loc)
        return f"{self.path}{':' + str(line) if line else ''}: field '{format_loc(loc)}'"


def format_loc(loc: tuple) -> str:
    """The dotted path of a key location, ``joints[0].axis`` (``<root>`` for the document)."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "<root>"


def load_plain(path: str | Path) -> Any:
    """The plain data of a YAML file (no line information kept)."""
    return LocatedYaml.from_file(path).data
