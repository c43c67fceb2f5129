"""The packages a model file's URLs name (``package://NAME/...`` and xacro's
``$(find NAME)``), through Drake's PackageMap: this package's own models, the package
whose package.xml is in the file's folder or the nearest one above it, and the folders
of ``ModelFile.package_paths``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from pathlib import Path

from pydrake.multibody.parsing import PackageMap

from drake_aerial.model.plant import MODELS_DIR, PACKAGE_NAME
from drake_aerial.validation import BadInputError, one_line


def _add_package_xml(package_map: PackageMap, xml: Path) -> None:
    """The package of one package.xml (a name already known keeps its first folder)."""
    try:
        name = ElementTree.parse(xml).getroot().findtext("name")
    except ElementTree.ParseError as e:
        raise BadInputError(f"{xml}: not a package.xml ({e})") from None
    if name and not package_map.Contains(name.strip()):
        try:
            package_map.AddPackageXml(str(xml))
        except Exception as e:  # noqa: BLE001 - Drake's errors are RuntimeErrors
            raise BadInputError(f"{xml}: {one_line(e)}") from None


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
    package under it (PackageMap.PopulateFromFolder). Returns the map."""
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
            package_map.PopulateFromFolder(str(folder))
    return package_map
