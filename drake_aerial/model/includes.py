"""The files an SDFormat model file includes (``<include><uri>``), found and read as the
model file itself is (``model.file_checks``) before Drake's parser reads them: a local
file (file://, an absolute path), a folder (its ``model.config`` and the model file it
names) or a ``package://`` / ``model://`` URL of a known package. Each is strict UTF-8,
bounded, well-formed, within the counts and the numbers' bounds, without kinematic loop
or an inverted joint limit;
the counts of the model with every include are bounded as a whole, and so is the number
of files included (bounds.MAX_MODEL_INCLUDES, repeats counted: a file included twice is
two models). A refusal names the included file (its name as the model file gives it).
"""

from __future__ import annotations

import os
from pathlib import Path

from pydrake.multibody.parsing import PackageMap

from drake_aerial import bounds
from drake_aerial.model import file_checks
from drake_aerial.validation import BadInputError, plain

_SCHEMES = ("package://", "model://")


def _resolve(uri: str, package_map: PackageMap) -> Path | None:
    """The local file or folder an include's URI names, as Drake resolves it (file://,
    an absolute path, a known package); None where Drake's parser is left to say what is
    wrong (an unknown package, another scheme, a relative path: SDFormat takes none)."""
    uri = uri.strip()
    if uri.startswith("file://"):
        return Path(uri[len("file://"):])
    for scheme in _SCHEMES:
        if uri.startswith(scheme):
            name, _, rest = uri[len(scheme):].partition("/")
            if not package_map.Contains(name):
                return None
            return Path(package_map.GetPath(name)) / rest
    path = Path(uri)
    return path if "://" not in uri and path.is_absolute() else None


def _model_files(folder: Path, what: str) -> list[Path]:
    """The model files a folder's model.config names (none without one: SDFormat says
    so)."""
    config = folder / "model.config"
    if not os.path.lexists(config):
        return []
    root = file_checks.parse(file_checks.read_text(config, f"{what}/model.config"),
                             f"{what}/model.config")
    return [folder / element.text.strip() for element in root.iter()
            if element.tag == "sdf" and element.text.strip()]


def check_includes(root: file_checks.Element, path: Path, package_map: PackageMap,
                   what: str) -> list[Path]:
    """Checks every file the SDFormat tree ``root`` of the file at ``path`` includes,
    recursively (module docstring); returns the files read."""
    total = file_checks.count(root)
    pending = [(root, what)]
    read: list[Path] = []
    while pending:
        tree, where = pending.pop()
        for element in tree.iter():
            uri = element.child("uri") if element.tag == "include" else None
            target = None if uri is None else _resolve(uri.text, package_map)
            if target is None or not os.path.lexists(target):
                continue  # (Drake's parser names what it cannot find)
            name = f"{where}: included file {plain(uri.text.strip(), 200)}"
            files = _model_files(target, name) if target.is_dir() else [target]
            for file in files:
                if len(read) >= bounds.MAX_MODEL_INCLUDES:
                    raise BadInputError(f"{what}: more than {bounds.MAX_MODEL_INCLUDES} "
                                        "files included (drake_aerial.bounds."
                                        "MAX_MODEL_INCLUDES)")
                inner = (name if file == target else
                         f"{name} (the file its model.config names)")
                included = file_checks.check_text(file_checks.read_text(file, inner), "sdf",
                                                  inner)
                read.append(file)
                for key, value in file_checks.count(included).items():
                    total[key] += value
                file_checks.check_counts(total, f"{what} with its includes")
                pending.append((included, inner))
    return read
