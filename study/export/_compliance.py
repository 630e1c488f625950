"""Joint compliances in the calibration folder: ``compliance.json`` and the URDF extension.

URDF has no element for a joint's elastic compliance (``<dynamics>`` holds damping and
friction only), so ``calibrated.urdf`` carries it in an element of its own namespace,
inside each ``<joint>``, which URDF parsers ignore::

    <robot name="ur5" xmlns:study="urn:study:compliance:1">
      <joint name="shoulder_lift_joint" type="revolute">
        ...
        <study:compliance rad_per_nm="1.0e-05" status="fitted"/>
      </joint>

The link angle is then q − c·τ for the encoder angle q and the gravity torque τ (Nm) on
the joint, the URDF's inertias with the payload at the tool. ``compliance.json`` holds the
same, with standard deviations, stiffnesses and the payload's centre of mass (see
:func:`study.calibration.compliance_summary`); ``parameters.json`` holds the values as
the parameters ``compliance_j1_rad_per_nm`` .. ``_j6_``, which is what
:func:`study.export.load_calibration` reads back.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from ._atomic import write_json

#: The XML namespace of the compliance element in ``calibrated.urdf``.
COMPLIANCE_NAMESPACE = "urn:study:compliance:1"
COMPLIANCE_TAG = f"{{{COMPLIANCE_NAMESPACE}}}compliance"


def add_compliance_elements(root: ET.Element, summary: dict[str, Any]) -> None:
    """Add a ``<study:compliance rad_per_nm=".." status=".."/>`` to each joint of ``summary``."""
    ET.register_namespace("study", COMPLIANCE_NAMESPACE)
    joints = {j.get("name"): j for j in root.findall("joint")}
    for entry in summary["joints"]:
        element = ET.SubElement(joints[entry["name"]], COMPLIANCE_TAG)
        element.set("rad_per_nm", repr(float(entry["compliance_rad_per_nm"])))
        element.set("status", entry["status"])


def read_urdf_compliance(path: str | Path) -> dict[str, float]:
    """The compliances (rad/Nm) a ``calibrated.urdf`` carries, by joint name."""
    root = ET.parse(path).getroot()
    out = {}
    for joint in root.findall("joint"):
        element = joint.find(COMPLIANCE_TAG)
        if element is not None:
            out[joint.get("name")] = float(element.get("rad_per_nm"))
    return out


def write_compliance(folder: Path, summary: dict[str, Any]) -> None:
    """``compliance.json``: the compliance summary (see the module docstring)."""
    write_json(Path(folder) / "compliance.json", {"format": COMPLIANCE_NAMESPACE, **summary})
