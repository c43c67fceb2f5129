"""xacro model files (``.xacro``, ``.urdf.xacro``) expanded to URDF text by the xacro
package, ``$(find NAME)`` resolved through Drake's PackageMap (``model.packages``).

pip's xacro resolves ``$(find)`` through ROS's ament index, absent here: its find
function is replaced while a file is expanded, and so is its ``open``: every file xacro
reads (the file, its includes, ``xacro.load_yaml``'s YAML) is read as the model file is
(``model.file_checks.read_text``: a regular file, bounded, strict UTF-8; XML without
entities). Every xacro error is one BadInputError line naming the file (its first line
only, reduced to what is safe to print: the lines after it quote the file).
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
from pathlib import Path

from pydrake.multibody.parsing import PackageMap

from drake_aerial.model import file_checks, redaction
from drake_aerial.model.prepare import to_xml
from drake_aerial.validation import BadInputError, plain, shown

SUFFIX = ".xacro"
_LOG = logging.getLogger(__name__)


def is_xacro(path: Path) -> bool:
    return path.suffix.lower() == SUFFIX


class _NoPackage(Exception):
    def __init__(self, name: str, known: list[str]):
        super().__init__(name)
        self.name, self.known = name, known


@contextlib.contextmanager
def _find_through(package_map: PackageMap):
    """xacro's ``$(find NAME)`` (and ``find()`` in expressions) read from the map."""
    from xacro import substitution_args

    def find(name):
        if not package_map.Contains(name):
            raise _NoPackage(name, sorted(package_map.GetPackageNames()))
        return package_map.GetPath(name)

    saved = substitution_args._eval_find, substitution_args._eval_dict["find"]
    substitution_args._eval_find = substitution_args._eval_dict["find"] = find
    try:
        yield
    finally:
        substitution_args._eval_find, substitution_args._eval_dict["find"] = saved


@contextlib.contextmanager
def _reads_strictly(path: Path):
    """xacro's ``open`` while it expands the file at ``path``: a file it reads, read as a
    model file is (a missing one left to xacro, which may take an optional include as
    absent); a refusal names the file (``xacro: NAME:LINE: ...``)."""
    import xacro

    def strict_open(file, mode="r", *args, **kwargs):
        if set(mode) - set("rt") or not os.path.lexists(file):
            return open(file, mode, *args, **kwargs)  # (xacro writes nothing here)
        own = os.path.realpath(file) == os.path.realpath(path)
        what = f"xacro: {'' if own else 'included file '}{plain(os.path.basename(file))}"
        text = file_checks.read_text(Path(file), what)
        if Path(file).suffix.lower() not in (".yaml", ".yml"):  # (xacro.load_yaml's)
            file_checks.parse(text, what)  # XML: well-formed, no entity, no deep nesting
        return io.StringIO(text)

    xacro.open = strict_open  # (a module global: found before the builtin)
    try:
        yield
    finally:
        del xacro.open


def _cause(error: BaseException):
    """The first _NoPackage or BadInputError among the exceptions xacro wrapped (its
    ``exc`` chain)."""
    seen = 0
    while error is not None and seen < 32:
        if isinstance(error, (_NoPackage, BadInputError)):
            return error
        error = getattr(error, "exc", None) or error.__cause__ or error.__context__
        seen += 1
    return None


def expand(path: Path, args: dict, package_map: PackageMap) -> str:
    """The URDF text of the xacro file at ``path`` with the arguments ``args``
    (``name:=value``)."""
    import xacro
    out, err = io.StringIO(), io.StringIO()
    try:
        with _find_through(package_map), _reads_strictly(path), \
                contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            document = xacro.process_file(str(path), mappings=dict(args))
    except Exception as error:  # noqa: BLE001 - xacro raises many types
        missing = _cause(error)
        if isinstance(missing, BadInputError):
            raise BadInputError(f"model file {path.name}: {missing}") from None
        if missing is not None:
            known = ", ".join(plain(name) for name in missing.known[:8]) + (
                ", ..." if len(missing.known) > 8 else "")
            raise BadInputError(
                f"model file {path.name}: $(find {plain(missing.name)}): no package "
                f"{shown(missing.name)} (known: {known}; give its folder in "
                "model_file.package_paths)") from None
        first = str(error).strip().splitlines()[0] if str(error).strip() else ""
        first = (redaction.safe(first, path, files=_read_by_xacro(path)) if first
                 else type(error).__name__)
        raise BadInputError(f"model file {path.name}: xacro: {first}") from None
    for line in err.getvalue().splitlines():
        if line.strip():
            _LOG.warning("model file %s: xacro: %s", path.name,
                         redaction.safe(line.strip(), path, files=_read_by_xacro(path)))
    return to_xml(document)


def _read_by_xacro(path: Path) -> list:
    """The files xacro has read (or was reading) for ``path``: its message may quote
    them."""
    import xacro
    names = list(xacro.all_includes) + list(xacro.filestack or [])
    return [Path(os.path.join(path.parent, name)) for name in names if name][:32]
