"""Drake's two-pass loading of a typed config from a file of named entries (a scenario,
a sweep), each pass read strictly first (drake_aerial.yaml_input), with one-line errors.
"""

import contextlib
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from drake_aerial import yaml_input
from drake_aerial.validation import BadInputError, one_line


#: Fields that name a file, resolved relative to the folder of the YAML file that gives
#: them (an absolute path stays as it is).
FILE_FIELDS = ("trajectory.knots_file", "model_file.file", "model.file")


def load_named(schema, kind: str, filename: str | Path, name: str, text: str = "{}", *,
               given_out: set | None = None):
    """Drake's two passes for a typed config (a scenario, a sweep): the entry ``name`` of
    a YAML file, then ``text`` on top, each read strictly first (drake_aerial.yaml_input:
    size, nesting, aliases, duplicate keys, quoted numbers, unknown fields). Not
    validated; errors are one-line BadInputErrors naming ``kind``, the file and the
    line. ``given_out``, when given, receives the dotted paths of the fields either pass
    gives."""
    filename = Path(filename)
    if not filename.is_file():
        raise BadInputError(f"{kind} file {str(filename)!r} "
                            f"{'is not a regular file' if filename.exists() else 'does not exist'}")
    file_text = yaml_input.read_text(filename, f"{kind} file")
    root = named_entries(yaml_input.parse(file_text, str(filename)), filename)
    if name not in root:
        raise BadInputError(f"no {kind} {name!r} in {filename} (it has: "
                            f"{', '.join(root)})")
    given = yaml_input.check_schema(root[name], schema, str(filename), path="")
    with one_line_errors(f"{kind} {name!r} of {filename.name}"):
        result = yaml_load_typed(schema=schema, data=entry_text(root[name]),
                                 defaults=schema())
    _resolve_file_fields(result, given, filename.absolute().parent)
    if given_out is not None:
        given_out.update(given)
    source = f"{kind}_text"
    text = yaml_input.decode(text, source)
    node = yaml_input.parse(text, source)
    if node is None:
        return result
    given_text = yaml_input.check_schema(node, schema, source, document_root=True)
    if given_out is not None:
        given_out.update(given_text)
    with one_line_errors(source):
        return yaml_load_typed(schema=schema, data=text, defaults=result)


def entry_text(node) -> str:
    """The YAML of one entry of a parsed file, written back from its node (its aliases
    and merge keys kept, anchored where the entry uses them): what Drake's typed load
    reads of the file's entry, its own lines and the templates they use, so that it
    parses those rather than the whole file again (Drake's parser is PyYAML's Python one,
    about 20 ms for the shipped scenarios; the entry's text 1-5 ms)."""
    return yaml.serialize(node, Dumper=_DUMPER)


_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def named_entries(node, filename: Path) -> dict:
    """{name: node} of a file of named entries (keys starting with _ are private, as in
    Drake's loader: anchors and templates)."""
    if not isinstance(node, yaml.MappingNode):
        raise BadInputError(f"{filename} must map names to entries (it is not a mapping)")
    return {key.value: value for key, value in node.value
            if isinstance(key.value, str) and not key.value.startswith("_")}


def _resolve_file_fields(config, given: set, folder: Path) -> None:
    for path in FILE_FIELDS:
        if path not in given:
            continue
        *parents, last = path.split(".")
        owner = config
        for part in parents:
            owner = getattr(owner, part, None)
        value = getattr(owner, last, None)
        if (isinstance(value, str) and value and "://" not in value
                and not Path(value).is_absolute()):
            setattr(owner, last, str(folder / value))


@contextlib.contextmanager
def one_line_errors(what: str):
    """Turns the YAML loader's errors (of several types) into one-line BadInputErrors."""
    try:
        yield
    except BadInputError:
        raise
    except Exception as e:  # noqa: BLE001 - yaml_load_typed raises many types
        raise BadInputError(f"bad {what}: {one_line(e)}") from None


__all__ = ["FILE_FIELDS", "load_named", "one_line_errors"]
