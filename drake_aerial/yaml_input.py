"""Strict reading of the YAML a user gives (scenario, sweep and knots files, override text),
before Drake's ``yaml_load_typed`` reads it into the typed dataclasses.

Drake's loader (PyYAML underneath) takes the last of two equal keys, turns a quoted
'1' into the number 1, expands aliases without bound, and fails with a Python traceback on
deep nesting. Here every document is first checked, with one-line ``BadInputError``s that
name the source and the line:

- a file is read only up to MAX_INPUT_BYTES (a text given inline as well), as UTF-8
  without NUL bytes;
- the YAML must parse, nest at most MAX_YAML_DEPTH deep and hold at most MAX_YAML_NODES
  nodes once every alias is expanded (an "alias bomb" of a few KB is refused at once);
- no key appears twice in a mapping; the only tags are the schema's own (``!Name`` of a
  variant) and YAML's standard ones (``!!python/...`` is refused);
- against the schema (the dataclass the document is read into): every key is a field,
  every tag names an option of its field, a list is within its bound
  (``bounds.LIST_BOUNDS``: walls, joints, waypoints, ...), and a number, a bool or a
  string is given as such: a quoted '1' is a string, refused where a number belongs.

With ``quiet`` (a file that a scenario names, e.g. a ``knots_file``), messages name the
field and the line but never quote the file's contents.
"""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from pathlib import Path

import numpy as np
import yaml

from drake_aerial.bounds import MAX_INPUT_BYTES, MAX_YAML_DEPTH, MAX_YAML_NODES
from drake_aerial.validation import BadInputError, count_bound

_STANDARD = "tag:yaml.org,2002:"
#: libyaml's parser when PyYAML has it: the checks' pass is then fast even on input that
#: the pure-Python scanner reads in quadratic time (thousands of open brackets).
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}\Z")


def read_text(path: str | Path, what: str, *, quiet: bool = False) -> str:
    """The text of a YAML input file, checked for size, encoding and NUL bytes."""
    path = Path(path)
    try:
        with open(path, "rb") as stream:
            data = stream.read(MAX_INPUT_BYTES + 1)
    except OSError as e:
        raise BadInputError(f"{what} {str(path)!r} cannot be read: "
                            f"{e.strerror or type(e).__name__}") from None
    if len(data) > MAX_INPUT_BYTES:
        raise BadInputError(f"{what} {str(path)!r} is larger than {MAX_INPUT_BYTES} bytes "
                            f"(the bound of a YAML input)")
    return decode(data, f"{what} {path}", quiet=quiet)


def decode(data: bytes | str, source: str, *, quiet: bool = False) -> str:
    """UTF-8 text without NUL bytes (YAML allows neither)."""
    if isinstance(data, bytes):
        try:
            data = data.decode("utf-8")
        except UnicodeDecodeError as e:
            line = data[:e.start].count(b"\n") + 1
            raise BadInputError(f"{source}:{line}: not UTF-8 text") from None
    if len(data) > MAX_INPUT_BYTES:
        raise BadInputError(f"{source} is longer than {MAX_INPUT_BYTES} characters (the "
                            "bound of a YAML input)")
    if "\0" in data:
        line = data[:data.index("\0")].count("\n") + 1
        raise BadInputError(f"{source}:{line}: a NUL byte (not YAML text)")
    return data


def parse(text: str, source: str, *, quiet: bool = False):
    """The document's node tree (None for an empty document), after the checks of
    nesting, size, duplicate keys and tags."""
    _check_events(text, source, quiet)
    try:
        node = yaml.compose(text, Loader=_LOADER)
    except yaml.YAMLError as e:
        raise BadInputError(_yaml_message(e, source, quiet)) from None
    if node is not None:
        _check_tree(node, source, quiet)
    return node


def _check_events(text: str, source: str, quiet: bool) -> None:
    """Nesting depth, by the parser's events (which do not recurse)."""
    depth = 0
    try:
        for event in yaml.parse(text, Loader=_LOADER):
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_YAML_DEPTH:
                    raise BadInputError(f"{source}:{_line(event)}: nested deeper than "
                                        f"{MAX_YAML_DEPTH} levels")
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
    except yaml.YAMLError as e:
        raise BadInputError(_yaml_message(e, source, quiet)) from None


def _check_tree(root, source: str, quiet: bool) -> None:
    """Expanded size (aliases counted as often as they are used), recursive aliases,
    duplicate keys and non-standard tags, in one pass over the distinct nodes."""
    sizes: dict[int, int] = {}
    open_nodes: set[int] = set()
    # An explicit stack (no recursion): (node, children done?).
    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            open_nodes.discard(key)
            children = _children(node)
            total = 1 + sum(sizes[id(child)] for child in children)
            if total > MAX_YAML_NODES:
                raise BadInputError(f"{source}:{_line(node)}: more than {MAX_YAML_NODES} "
                                    "nodes once its aliases are expanded")
            sizes[key] = total
            continue
        if key in sizes:
            continue
        if key in open_nodes:
            raise BadInputError(f"{source}:{_line(node)}: an alias refers to a node that "
                                "contains it (a recursive document)")
        _check_tag(node, source)
        if isinstance(node, yaml.MappingNode):
            _check_keys(node, source, quiet)
        open_nodes.add(key)
        stack.append((node, True))
        stack.extend((child, False) for child in _children(node))


def _children(node) -> list:
    if isinstance(node, yaml.MappingNode):
        return [item for pair in node.value for item in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _check_tag(node, source: str) -> None:
    tag = node.tag or ""
    if tag.startswith(_STANDARD):
        kind = tag[len(_STANDARD):]
        if kind not in ("str", "int", "float", "bool", "null", "map", "seq", "merge",
                        "timestamp", "binary"):
            raise BadInputError(f"{source}:{_line(node)}: the tag !!{kind.split(':')[0]} is "
                                "not allowed (only the schema's !Name tags)")
    elif not tag.startswith("!") or tag.startswith("!!"):
        raise BadInputError(f"{source}:{_line(node)}: a tag that is not the schema's "
                            "(!Name)")


def _check_keys(node, source: str, quiet: bool) -> None:
    seen = set()
    for key, _ in node.value:
        if not isinstance(key, yaml.ScalarNode):
            raise BadInputError(f"{source}:{_line(key)}: a key that is not a plain name")
        if key.tag == _STANDARD + "merge":
            continue
        if key.value in seen:
            raise BadInputError(f"{source}:{_line(key)}: the key {_name(key.value, quiet)} appears "
                                "twice in one mapping")
        seen.add(key.value)


# ----- against the schema ---------------------------------------------------------------
def check_schema(node, schema, source: str, *, path: str = "", quiet: bool = False,
                 document_root: bool = False) -> set:
    """Checks the document ``node`` against the type ``schema`` (a dataclass, or a Drake
    config bound from C++); returns the dotted paths of the fields it gives. At a
    ``document_root``, keys that start with _ are skipped (Drake's loader drops them
    there: anchors and templates)."""
    given: set[str] = set()
    if document_root and isinstance(node, yaml.MappingNode):
        node = yaml.MappingNode(node.tag, [
            (key, value) for key, value in node.value
            if not (isinstance(key, yaml.ScalarNode) and key.value.startswith("_"))],
            node.start_mark, node.end_mark)
    _check_value(node, schema, path, _Where(source, quiet), given)
    return given


@dataclasses.dataclass
class _Where:
    source: str
    quiet: bool

    def error(self, node, path: str, problem: str) -> BadInputError:
        where = f"{path}: " if path else ""
        return BadInputError(f"{self.source}:{_line(node)}: {where}{problem}")


def _check_value(node, schema, path: str, where: _Where, given: set, *,
                 chosen: bool = False) -> None:
    given.add(path)
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        _check_union(node, schema, path, where, given)
        return
    tag = node.tag or ""
    if not chosen and tag.startswith("!") and not tag.startswith(_STANDARD):
        raise where.error(node, path, f"the tag {_name(tag, where.quiet)} is not allowed here "
                                      "(a !Name tag chooses among a field's variants)")
    if origin is list or schema is np.ndarray:
        if not isinstance(node, yaml.SequenceNode):
            raise where.error(node, path, "must be a list")
        item = typing.get_args(schema)[0] if origin is list else None
        for i, child in enumerate(node.value):
            if item is None:  # an array: numbers, or lists of them
                if isinstance(child, yaml.SequenceNode):
                    _check_value(child, np.ndarray, f"{path}[{i}]", where, given)
                else:
                    _check_scalar(child, float, f"{path}[{i}]", where)
            else:
                _check_value(child, item, f"{path}[{i}]", where, given)
    elif origin in (dict, typing.Dict) or schema is dict:
        if not isinstance(node, yaml.MappingNode):
            raise where.error(node, path, "must be a mapping")
        args = typing.get_args(schema)
        for key, value in _items(node):
            if args:
                _check_value(value, args[1], _join(path, key.value), where, given)
    elif schema in (bool, int, float, str) or schema is Path:
        _check_scalar(node, str if schema is Path else schema, path, where)
    else:
        fields = _field_types(schema)
        if fields is None:
            return  # a type this module does not know: Drake's loader judges it
        if not isinstance(node, yaml.MappingNode):
            raise where.error(node, path, f"must be a mapping of {_type_name(schema)} "
                                          "fields")
        for key, value in _items(node):
            if key.value not in fields:
                raise where.error(key, path, f"the field {_name(key.value, where.quiet)} is "
                                             f"not one of {_type_name(schema)}'s")
            _check_count(value, schema, key.value, _join(path, key.value), where)
            _check_value(value, fields[key.value], _join(path, key.value), where, given)


def _check_count(node, schema, field: str, path: str, where: _Where) -> None:
    """A list within its bound (drake_aerial.bounds.LIST_BOUNDS), before any entry of it is
    read."""
    found = count_bound(schema, field)
    if found is not None and isinstance(node, yaml.SequenceNode) and \
            len(node.value) > found[1]:
        raise BadInputError(f"{where.source}:{_line(node)}: {path} has {len(node.value)} "
                            f"entries, more than {found[1]} (drake_aerial.bounds.{found[0]})")


def _check_union(node, schema, path: str, where: _Where, given: set) -> None:
    options = typing.get_args(schema)
    if isinstance(node, yaml.ScalarNode) and node.tag == _STANDARD + "null":
        if type(None) in options:
            return
        raise where.error(node, path, "must not be null")
    options = [o for o in options if o is not type(None)]
    tag = node.tag or ""
    if tag.startswith("!") and not tag.startswith(_STANDARD):
        names = {_type_name(o).split("[")[0]: o for o in options
                 if o not in (bool, int, float, str)}  # (scalars take no tag)
        if tag[1:] not in names:
            raise where.error(node, path, f"the tag {_name(tag, where.quiet)} is not one of "
                                          f"{', '.join('!' + n for n in names)}")
        _check_value(node, names[tag[1:]], path, where, given, chosen=True)
    else:
        _check_value(node, options[0], path, where, given)  # Drake: the first option


def _check_scalar(node, schema, path: str, where: _Where) -> None:
    if not isinstance(node, yaml.ScalarNode):
        raise where.error(node, path, f"must be {_article(schema)}, not a "
                                      f"{'list' if isinstance(node, yaml.SequenceNode) else 'mapping'}")
    if schema is str:
        if not node.style and node.tag != _STANDARD + "str":  # plain: None, or libyaml's ''

            raise where.error(node, path, "must be a string (quote it)")
        return
    if node.style in ("'", '"'):
        shown = "" if where.quiet else f" ({node.value!r})"
        raise where.error(node, path, f"must be {_article(schema)}, not a quoted string"
                                      f"{shown}: write it without quotes")
    if not _plain_scalar_is(node, schema):
        shown = "" if where.quiet or len(node.value) > 40 else f" ({node.value!r})"
        raise where.error(node, path, f"must be {_article(schema)}{shown}")


def _plain_scalar_is(node, schema) -> bool:
    """Whether an unquoted scalar reads as ``schema`` (bool, int or float) as Drake reads
    it: YAML's own resolution, or (for YAML 1.1's plain 1e-3, inf) Python's number
    parsers."""
    kind = node.tag[len(_STANDARD):] if node.tag.startswith(_STANDARD) else None
    if schema is bool:
        return kind == "bool"
    if kind not in ("int", "float", "str"):
        return False
    try:
        value = float(node.value) if kind == "str" else float(yaml.safe_load(node.value))
    except (ValueError, OverflowError):
        return False
    return schema is float or (math.isfinite(value) and value.is_integer())


def _items(node):
    """The (key, value) pairs of a mapping, those of its merge keys (<<) included."""
    for key, value in node.value:
        if key.tag == _STANDARD + "merge":
            merged = value.value if isinstance(value, yaml.SequenceNode) else [value]
            for part in merged:
                if isinstance(part, yaml.MappingNode):
                    yield from _items(part)
        else:
            yield key, value


def _field_types(schema) -> dict | None:
    if isinstance(schema, type) and dataclasses.is_dataclass(schema):
        return typing.get_type_hints(schema)
    fields = getattr(schema, "__fields__", None)  # Drake's C++ configs (SimulatorConfig)
    if isinstance(fields, (tuple, list)):
        return {f.name: f.type for f in fields}
    return None


def _type_name(schema) -> str:
    return getattr(schema, "__name__", str(schema))


def _article(schema) -> str:
    return {bool: "true or false", int: "an integer", float: "a number",
            str: "a string"}[schema]


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else str(key)


def _name(text: str, quiet: bool = False) -> str:
    """A key or tag as a message shows it: itself when it is a short name, else not."""
    if not quiet and _IDENTIFIER.match(text.lstrip("!")):
        return repr(text)
    return "(not shown)" if quiet else "(not a plain name)"


def _line(item) -> int:
    mark = getattr(item, "start_mark", None)
    return mark.line + 1 if mark is not None else 0


def _yaml_message(error: yaml.YAMLError, source: str, quiet: bool) -> str:
    mark = getattr(error, "problem_mark", None) or getattr(error, "context_mark", None)
    line = f":{mark.line + 1}" if mark is not None else ""
    problem = getattr(error, "problem", None) or str(error).splitlines()[0]
    if quiet:  # the parser's words only, without what it quotes of the file
        problem = re.sub(r"'[^']*'|\"[^\"]*\"", "(not shown)", problem)
    return f"{source}{line}: not valid YAML: {' '.join(str(problem).split())}"


__all__ = ["check_schema", "decode", "parse", "read_text"]
