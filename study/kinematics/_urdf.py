"""Reading URDF files safely, and writing calibrated ones.

URDFs come from the internet: they are parsed with ``defusedxml`` (entity expansion
refused), and every mesh they name must have a mesh extension and resolve inside the
URDF's own package folders.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import defusedxml.ElementTree as SafeET
from defusedxml import DefusedXmlException

from study.errors import RobotError

MESH_EXTENSIONS = (".stl", ".dae", ".obj")


def parse_urdf(path: Path) -> Any:
    """Parse a URDF with entity expansion refused; return the root element."""
    if not path.is_file():
        raise RobotError(f"{path}: URDF file not found")
    try:
        root = SafeET.parse(str(path)).getroot()
    except DefusedXmlException as error:
        raise RobotError(
            f"{path}: refused: the URDF uses XML entities or DTDs ({type(error).__name__})"
        ) from None
    except SafeET.ParseError as error:
        raise RobotError(f"{path}: malformed XML: {error}") from None
    if root.tag != "robot":
        raise RobotError(f"{path}: root element is <{root.tag}>, expected <robot>")
    return root


def resolve_mesh(filename: str, urdf_path: Path, package_dirs: tuple[Path, ...]) -> Path:
    """The file a URDF mesh reference points at, refused unless it is a mesh inside the package folders."""
    if not filename.lower().endswith(MESH_EXTENSIONS):
        raise RobotError(
            f"{urdf_path}: mesh {filename!r} refused: expected one of {', '.join(MESH_EXTENSIONS)}"
        )
    roots = [Path(d).resolve() for d in package_dirs] + [urdf_path.parent.resolve()]
    if filename.startswith("package://"):
        relative = filename[len("package://") :]
        package = relative.split("/", 1)[0]
        if package in ("", ".", ".."):  # "package:///etc/x.stl" would make "/" a package root
            raise RobotError(
                f"{urdf_path}: mesh {filename!r} refused: expected package://PACKAGE/path, a package name first"
            )
        # ROS convention: the package is a folder of that name above the URDF
        homes = [a.parent for a in urdf_path.resolve().parents if a.name == package]
        roots += [home / package for home in homes]
        candidates = [Path(d) / relative for d in list(package_dirs) + homes]
    elif filename.startswith("file://") or os.path.isabs(filename):
        candidates = [Path(filename.removeprefix("file://"))]
    else:
        candidates = [urdf_path.parent / filename]
    for candidate in candidates:
        resolved = candidate.resolve()
        inside = any(resolved.is_relative_to(root) for root in roots)
        if not inside:
            raise RobotError(
                f"{urdf_path}: mesh {filename!r} refused: it points outside the URDF's package folders"
            )
        if resolved.is_file():
            return resolved
    raise RobotError(
        f"{urdf_path}: mesh {filename!r} not found in {', '.join(map(str, package_dirs))}"
    )


def check_urdf(path: Path, package_dirs: tuple[Path, ...]) -> list[Path]:
    """Parse ``path`` safely and check every mesh it names; return the resolved meshes."""
    root = parse_urdf(path)
    meshes = []
    for mesh in root.iter("mesh"):
        filename = mesh.get("filename")
        if filename is None:
            raise RobotError(f"{path}: a <mesh> element has no filename")
        meshes.append(resolve_mesh(filename, path, package_dirs))
    return meshes
