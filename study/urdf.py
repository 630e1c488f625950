"""Reading URDF files safely, and writing calibrated ones.

URDFs come from the internet: they are parsed with ``defusedxml`` (entity expansion
refused), and every mesh they name must have a mesh extension and resolve inside the
URDF's own package folders.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import defusedxml.ElementTree as SafeET
import numpy as np
from defusedxml import DefusedXmlException

from .errors import RobotError

MESH_EXTENSIONS = (".stl", ".dae", ".obj")


def parse_urdf(path: Path):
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


def _format(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _origin(element, placement: np.ndarray) -> None:
    import pinocchio as pin

    origin = element.find("origin")
    if origin is None:
        origin = ET.SubElement(element, "origin")
    origin.set("xyz", _format(placement[:3, 3]))
    origin.set("rpy", _format(pin.rpy.matrixToRpy(placement[:3, :3])))


def calibrated_urdf_text(
    robot,
    model,
    measured_point_in_tool: np.ndarray | None = None,
    tool_in_joint6: np.ndarray | None = None,
) -> str:
    """The robot's URDF with the joint origins of a calibrated Pinocchio model.

    Joint names, order, links, base and tool frames are kept; mesh references become
    absolute paths to the files they resolved to, so they keep resolving wherever the
    URDF is written.

    Args:
        robot: the :class:`study.robot.Robot` whose URDF is rewritten.
        model: a Pinocchio model from :meth:`study.robot.Robot.model_with_links`.
        measured_point_in_tool: (3,) the measured point in the tool frame, m: written as
            a link ``measured_point`` fixed to the tool frame (default: its origin).
        tool_in_joint6: (4, 4) the calibrated tool frame relative to joint 6 (default:
            the one of ``model``).
    """
    root = parse_urdf(robot.spec.urdf_path)
    joints = {j.get("name"): j for j in root.findall("joint")}
    parent_of = {
        j.find("child").get("link"): j for j in joints.values() if j.find("child") is not None
    }
    for i, name in enumerate(robot.joint_names, start=1):
        joint = joints[name]
        parent_link = joint.find("parent").get("link")
        link_in_joint = model.frames[model.getFrameId(parent_link)].placement.homogeneous
        _origin(joint, np.linalg.inv(link_in_joint) @ model.jointPlacements[i].homogeneous)
    tool_frame = model.frames[robot.tool_frame_id]
    if tool_in_joint6 is None:
        tool_in_joint6 = tool_frame.placement.homogeneous
    tool_joint = parent_of.get(robot.tool_frame)
    if tool_joint is not None:
        parent_link = tool_joint.find("parent").get("link")
        link_in_joint = model.frames[model.getFrameId(parent_link)].placement.homogeneous
        _origin(tool_joint, np.linalg.inv(link_in_joint) @ tool_in_joint6)
    point = np.zeros(3) if measured_point_in_tool is None else measured_point_in_tool
    ET.SubElement(root, "link", name="measured_point")
    fixed = ET.SubElement(root, "joint", name="measured_point_fixed_joint", type="fixed")
    ET.SubElement(fixed, "parent", link=robot.tool_frame)
    ET.SubElement(fixed, "child", link="measured_point")
    ET.SubElement(fixed, "origin", xyz=_format(point), rpy="0.0 0.0 0.0")
    for mesh in root.iter("mesh"):
        mesh.set(
            "filename",
            str(resolve_mesh(mesh.get("filename"), robot.spec.urdf_path, robot.spec.package_dirs)),
        )
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
