"""xacro model files (``.xacro``, ``.urdf.xacro``) expanded to URDF text by the xacro
package, ``$(find NAME)`` resolved through Drake's PackageMap (``model.packages``).

pip's xacro resolves ``$(find)`` through ROS's ament index, absent here: its find
function is replaced while a file is expanded. Every xacro error is one BadInputError
line naming the file (its first line only: the lines after it quote the file).
"""

from __future__ import annotations

import contextlib
import io
import logging
from pathlib import Path

from pydrake.multibody.parsing import PackageMap

from drake_aerial.model import redaction
from drake_aerial.validation import BadInputError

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


def _cause(error: BaseException):
    """The first _NoPackage among the exceptions xacro wrapped (its ``exc`` chain)."""
    seen = 0
    while error is not None and seen < 32:
        if isinstance(error, _NoPackage):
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
        with _find_through(package_map), contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err):
            document = xacro.process_file(str(path), mappings=dict(args))
    except Exception as error:  # noqa: BLE001 - xacro raises many types
        missing = _cause(error)
        if missing is not None:
            known = ", ".join(missing.known[:8]) + (", ..." if len(missing.known) > 8 else "")
            raise BadInputError(
                f"model file {path.name}: $(find {missing.name}): no package "
                f"{missing.name!r} (known: {known}; give its folder in "
                "model_file.package_paths)") from None
        first = str(error).strip().splitlines()[0] if str(error).strip() else ""
        first = redaction.safe(first, path) if first else type(error).__name__
        raise BadInputError(f"model file {path.name}: xacro: {first}") from None
    for line in err.getvalue().splitlines():
        if line.strip():
            _LOG.warning("model file %s: xacro: %s", path.name,
                         redaction.safe(line.strip(), path))
    return document.toxml()
