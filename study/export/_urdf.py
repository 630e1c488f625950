"""The calibrated URDF: the nominal file with its joint origins rewritten."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from study.kinematics import TableSpec, parse_urdf, resolve_mesh, table_urdf


def _format(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _origin(element, placement: np.ndarray) -> None:
    import pinocchio as pin

    origin = element.find("origin")
    if origin is None:
        origin = ET.SubElement(element, "origin")
    origin.set("xyz", _format(placement[:3, 3]))
    origin.set("rpy", _format(pin.rpy.matrixToRpy(placement[:3, :3])))


def _nominal_urdf(robot):
    """The robot's URDF (root element); a robot from a D-H table gets one of its model."""
    if isinstance(robot.spec, TableSpec):
        return table_urdf(robot, robot.model)
    return parse_urdf(robot.spec.urdf_path)


def calibrated_urdf_text(
    robot,
    model,
    measured_point_in_tool: np.ndarray | None = None,
    tool_in_joint6: np.ndarray | None = None,
    compliance: dict | None = None,
) -> str:
    """The robot's URDF with the joint origins of a calibrated Pinocchio model.

    Joint names, order, links, base and tool frames are kept (a robot built from a D-H
    table gets a URDF of its model, links without geometry or mass); mesh references become
    absolute paths to the files they resolved to, so they keep resolving wherever the
    URDF is written.

    Args:
        robot: the :class:`study.robot.Robot` whose URDF is rewritten.
        model: a Pinocchio model from :meth:`study.robot.Robot.model_with_links`.
        measured_point_in_tool: (3,) the measured point in the tool frame, m: written as
            a link ``measured_point`` fixed to the tool frame (default: its origin).
        tool_in_joint6: (4, 4) the calibrated tool frame relative to joint 6 (default:
            the one of ``model``).
        compliance: a :func:`study.calibration.compliance_summary`: each joint's
            compliance in a ``<study:compliance>`` element (see
            :mod:`study.export._compliance`); None writes none.
    """
    root = _nominal_urdf(robot)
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
    if compliance is not None:
        from ._compliance import add_compliance_elements

        add_compliance_elements(root, compliance)
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
