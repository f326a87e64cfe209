"""Where a scenario's files are: the ``statrl_drake_models`` package and ``systems/``.

Model files resolve through the package map of ``models/urdf/package.xml``
(``package://statrl_drake_models/...``) and Drake's own packages; a bare task name resolves
to ``systems/<name>.yaml``.
"""

from pathlib import Path

from pydrake.multibody.parsing import PackageMap

__all__ = [
    "PACKAGE_NAME",
    "models_package_xml",
    "package_map",
    "resolve_model_file",
    "systems_dir",
]

PACKAGE_NAME = "statrl_drake_models"
"""The name model directives give the package's own models (``package://statrl_drake_models``)."""
_PACKAGE_DIR = Path(__file__).resolve().parents[2]


def _data_dir(name: str) -> Path:
    """``models/`` or ``systems/``: inside the installed package (a wheel ships them as
    ``statrl_drake/models`` and ``statrl_drake/systems``), else beside the package in the
    source tree (a checkout or an editable install)."""
    inside = _PACKAGE_DIR / name
    return inside if inside.is_dir() else _PACKAGE_DIR.parent / name


def models_package_xml() -> Path:
    """``models/urdf/package.xml``, the manifest of the ``statrl_drake_models`` package."""
    return _data_dir("models") / "urdf" / "package.xml"


def systems_dir() -> Path:
    """The directory of the scenario files, ``systems/``."""
    return _data_dir("systems")


def package_map() -> PackageMap:
    """A Drake PackageMap that knows ``statrl_drake_models`` (and Drake's own packages)."""
    packages = PackageMap()
    packages.AddPackageXml(str(models_package_xml()))
    return packages


def resolve_model_file(uri: str, packages: PackageMap | None = None) -> Path:
    """The file a model URI (``package://pkg/rel`` or a path) points to; raises if absent."""
    packages = package_map() if packages is None else packages
    if uri.startswith("package://"):
        name, _, relative = uri[len("package://") :].partition("/")
        if not packages.Contains(name):
            raise FileNotFoundError(f"unknown package {name!r} in {uri!r}")
        path = Path(packages.GetPath(name)) / relative
    elif uri.startswith("file://"):
        path = Path(uri[len("file://") :])
    else:
        path = Path(uri)
    if not path.is_file():
        raise FileNotFoundError(f"{uri!r} resolves to {path}, which does not exist")
    return path
