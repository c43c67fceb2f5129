"""The packages a model file's URLs name (``package://NAME/...`` and xacro's
``$(find NAME)``), through Drake's PackageMap: this package's own models, the package
whose package.xml is in the file's folder or the nearest one above it, and the folders
of ``ModelFile.package_paths``.
"""

from __future__ import annotations

import collections
import os
from pathlib import Path

from pydrake.multibody.parsing import PackageMap

from drake_aerial import bounds
from drake_aerial.model import file_checks
from drake_aerial.model.plant import MODELS_DIR, PACKAGE_NAME
from drake_aerial.validation import BadInputError


def _add_package_xml(package_map: PackageMap, xml: Path) -> None:
    """The package of one package.xml (a name already known keeps its first folder),
    read as a model file is (``model.file_checks``: bounded, strict UTF-8, no entity);
    a refusal quotes nothing of it."""
    text = file_checks.read_text(xml)
    root = file_checks.parse(text, str(xml))
    if root.tag != "package":
        raise BadInputError(f"{xml}: not a package.xml (its root element is not <package>)")
    name = root.child("name")
    if name is not None and name.text.strip() and not package_map.Contains(name.text.strip()):
        try:
            package_map.AddPackageXml(str(xml))
        except Exception:  # noqa: BLE001 - Drake's errors are RuntimeErrors
            raise BadInputError(f"{xml}: not a package.xml Drake reads") from None


def _package_xmls(folder: Path) -> list[Path]:
    """The package.xml files under ``folder`` (what PopulateFromFolder finds), breadth
    first in name order, hidden folders (.git) left out; the folders looked through
    bounded (bounds.MAX_PACKAGE_FOLDERS); a folder reached twice (a symbolic link's loop)
    is looked through once."""
    found, seen, pending = [], set(), collections.deque([folder])
    while pending:
        current = pending.popleft()
        key = os.path.realpath(current)
        if key in seen:
            continue
        seen.add(key)
        if len(seen) > bounds.MAX_PACKAGE_FOLDERS:
            raise BadInputError(f"model_file.package_paths: {folder} holds more than "
                                f"{bounds.MAX_PACKAGE_FOLDERS} folders to look through for "
                                "package.xml files (drake_aerial.bounds.MAX_PACKAGE_FOLDERS): "
                                "give the folder of the package itself")
        try:
            entries = sorted(os.scandir(current), key=lambda entry: entry.name)
            for entry in entries:
                if entry.name == "package.xml" and entry.is_file():
                    found.append(Path(entry.path))
                elif not entry.name.startswith(".") and entry.is_dir():
                    pending.append(Path(entry.path))
        except OSError:
            continue  # (unreadable: as for PopulateFromFolder, it holds no package)
    return found


def package_folders(path: Path, package_paths) -> list[Path]:
    """The folders of ``package_paths`` (a relative one is relative to the model file's
    folder), each checked to be a folder."""
    folders = []
    for entry in package_paths:
        folder = Path(entry).expanduser()
        if not folder.is_absolute():
            folder = path.parent / folder
        if not folder.is_dir():
            raise BadInputError(f"model_file.package_paths: {entry!r} is not a folder "
                                f"(looked for {folder})")
        folders.append(folder)
    return folders


def populate(package_map: PackageMap, path: Path, package_paths=()) -> PackageMap:
    """Adds the packages of the model file at ``path`` to ``package_map``: this package's
    models, the file's own package (the package.xml in its folder or the nearest parent),
    then each folder of ``package_paths``: its package.xml, or, without one, every
    package under it (as PackageMap.PopulateFromFolder, bounded: ``_package_xmls``).
    Returns the map."""
    if not package_map.Contains(PACKAGE_NAME):
        package_map.AddPackageXml(str(MODELS_DIR / "package.xml"))
    for folder in [path.parent, *path.parent.parents]:
        if (folder / "package.xml").is_file():
            _add_package_xml(package_map, folder / "package.xml")
            break
    for folder in package_folders(path, package_paths):
        if (folder / "package.xml").is_file():
            _add_package_xml(package_map, folder / "package.xml")
        else:
            for xml in _package_xmls(folder):
                _add_package_xml(package_map, xml)
    return package_map
