"""The robot: one kinematic chain for every arm, from its URDF or from a D-H table.

A :class:`Robot` is the Pinocchio model of a serial chain (revolute and prismatic joints,
any number), its base and tool frames and its sampling limits. Each joint frame is seen
through a frame whose z axis is the joint axis, so that every link of the chain reads
``link_i · motion_z(q_i)`` (a rotation about z, or a translation along it): the form the
calibration models of :mod:`study.models` build on. ``dh_to_joint[i]`` is the joint frame
seen from that frame i.

What the robot has is declared by typed attributes, never by the file it came from:

- ``dh_form`` (:class:`~study.kinematics.SerialDH` or None): the modified D-H table
  derived from the joint axes (:func:`~study.kinematics.dh_from_chain`), wherever one
  exists;
- ``dh`` (:class:`~study.kinematics.DHTable` or None): that table where it is six revolute
  rows starting at the base frame. The robot's frames are then the D-H frames themselves
  (``dh_to_joint`` maps D-H frame i to joint frame i), so the typed D-H models and the
  compiled kernel apply; otherwise the frames are the *aligned* ones (the joint frame
  turned so that z is the joint axis);
- ``collision_model``: whether the links carry collision meshes (a robot built from a D-H
  table has none); inertias are read off the model (:func:`~study.kinematics.has_inertias`).

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> robot = load_robot("tiago")
    >>> robot.n_joints, robot.joint_kinds[:2], robot.joint_names[-1], robot.dh is None
    (8, ('prismatic', 'revolute'), 'arm_7_joint', True)
    >>> ur5 = load_robot("ur5")
    >>> ur5.n_joints, ur5.dh is not None, ur5.collision_model
    (6, True, True)
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin

from study.errors import RobotError

from ._chain import link_transform
from ._dh import N_JOINTS, DHOffsets, DHTable
from ._dhderive import DH_FORM_TOL, SerialDH, derive_dh
from ._serial import RobotSpec, TableSpec, aligning_rotation, axis_and_kind, frame_id, urdf_model
from ._workcell import Workcell

#: A typed ``[dh]`` table must agree with the derived one to this, rad and m.
CHAIN_TOL_M = 1e-7
_COLUMNS = ("alpha_rad", "a_m", "theta_rad", "d_m")


def _se3(matrix: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(matrix[:3, :3]), np.ascontiguousarray(matrix[:3, 3]))


class Robot:
    """A serial arm of any length (module docstring).

    Positions in m in ``base_frame``; revolute joints in rad, prismatic ones in m.

    Args:
        spec: the validated description (:func:`~study.kinematics.read_spec` or
            :func:`~study.kinematics.read_table_spec`).
        model: the chain's Pinocchio model where the description builds it in code (a D-H
            table, :func:`~study.kinematics.table_model`); None: the URDF's.

    Raises:
        RobotError: a joint or frame is missing, a joint is neither revolute nor
            prismatic, the chain is not serial, the tool is not on its last joint, or a
            typed ``[dh]`` table does not reproduce the derived one.
    """

    def __init__(self, spec: RobotSpec | TableSpec, model: pin.Model | None = None):
        self.spec, self.name = spec, spec.name
        self.collision_model = model is None
        #: The ``[workcell]`` the file declares (mounting plane, tracker), or None.
        self.workcell: Workcell | None = spec.workcell
        self.convention = spec.convention if isinstance(spec, TableSpec) else None
        if model is None:
            assert isinstance(spec, RobotSpec)
            model = urdf_model(spec)
        self.model = model
        self._check_chain()
        base_id = frame_id(model, spec.base_frame)
        self.tool_frame_id = frame_id(model, spec.tool_frame)
        self.n_joints = model.njoints - 1
        self.base_frame, self.tool_frame = spec.base_frame, spec.tool_frame
        self.joint_names = list(model.names[1:])
        axes = [axis_and_kind(model, i, str(spec.source)) for i in range(1, model.njoints)]
        self.joint_kinds = tuple(kind for _, kind in axes)
        self.data = model.createData()
        pin.framesForwardKinematics(model, self.data, pin.neutral(model))
        self.base_in_world = self.data.oMf[base_id].homogeneous
        align = [aligning_rotation(axis) for axis, _ in axes]
        self.dh_to_joint = [np.linalg.inv(r) for r in align]
        self.tool_in_flange = align[-1].T @ model.frames[self.tool_frame_id].placement.homogeneous
        self.lower_rad = np.array(model.lowerPositionLimit) if spec.lower is None else spec.lower
        self.upper_rad = np.array(model.upperPositionLimit) if spec.upper is None else spec.upper
        self._set_links()
        self.dh_form = self._derive()
        self.dh = self._typed_dh()

    def _check_chain(self) -> None:
        spec, model, where = self.spec, self.model, str(self.spec.source)
        joints = spec.joints if spec.joints is not None else tuple(model.names[1:])
        if tuple(model.names[1:]) != joints or any(
            model.parents[i] != i - 1 for i in range(1, model.njoints)
        ):
            raise RobotError(
                f"{where} [chain]: joints {', '.join(joints)} are not a serial chain in "
                f"this order from the base (the reduced model has {', '.join(model.names[1:])})"
            )
        source = spec.source if isinstance(spec, TableSpec) else spec.urdf_path
        for key in ("base_frame", "tool_frame"):
            name = getattr(spec, key)
            if not model.existFrame(name):
                frames = ", ".join(f.name for f in model.frames)
                raise RobotError(
                    f"{where}: key {key!r}: frame {name!r} is not in {source.name}; "
                    f"frames are {frames}"
                )
        if model.frames[frame_id(model, spec.base_frame)].parentJoint != 0:
            raise RobotError(f"{where}: base frame {spec.base_frame!r} moves with a chain joint")
        if model.frames[frame_id(model, spec.tool_frame)].parentJoint != model.njoints - 1:
            raise RobotError(f"{where}: tool frame {spec.tool_frame!r} is not on the last joint")

    def _set_links(self) -> None:
        """``nominal_links`` and ``reach_m`` for the current frames."""
        links, parent = [], self.base_in_world
        for i in range(self.n_joints):
            placement = self.model.jointPlacements[i + 1].homogeneous
            links.append(np.linalg.inv(parent) @ placement @ np.linalg.inv(self.dh_to_joint[i]))
            parent = np.linalg.inv(self.dh_to_joint[i])
        #: The n links (4, 4): frame i-1 (the base frame for i = 1) to frame i at q = 0.
        self.nominal_links = links
        lengths = [np.linalg.norm(link[:3, 3]) for link in links]
        strokes = [
            max(abs(lo), abs(hi))
            for lo, hi, kind in zip(self.lower_rad, self.upper_rad, self.joint_kinds, strict=True)
            if kind == "prismatic"
        ]
        #: An upper bound of the distance from the base origin to the tool in the limits, m.
        self.reach_m = float(
            sum(lengths) + sum(strokes) + np.linalg.norm(self.tool_in_flange[:3, 3])
        )

    def _derive(self) -> SerialDH | None:
        """The derived D-H table, or None where the chain has none (a typed table must)."""
        try:
            return derive_dh(self)
        except RobotError:
            if isinstance(self.spec, RobotSpec) and self.spec.dh_check is not None:
                raise
            return None

    def _typed_dh(self) -> DHTable | None:
        """The six-row revolute table from the base frame, the robot's frames moved onto it."""
        form, spec = self.dh_form, self.spec
        check = spec.dh_check if isinstance(spec, RobotSpec) else None
        typed = (
            form is not None
            and form.n_joints == N_JOINTS
            and set(form.kinds) == {"revolute"}
            and np.allclose(form.dh0_in_base, np.eye(4), rtol=0.0, atol=DH_FORM_TOL)
        )
        if check is not None and isinstance(spec, RobotSpec) and not typed:
            raise RobotError(
                f"{spec.source}: the [dh] table does not reproduce "
                f"{spec.urdf_path.name}: its chain has no six-row revolute D-H form"
            )
        if not typed or form is None:
            return None
        table = DHTable(form.alpha_rad, form.a_m, form.theta_rad, form.d_m)
        if check is not None and isinstance(spec, RobotSpec):
            _compare(table, check, spec)
        self.dh_to_joint = [
            c @ j for c, j in zip(form.aligned_in_dh, self.dh_to_joint, strict=True)
        ]
        self.tool_in_flange = form.tool_in_last
        self._set_links()
        # the robot's frames are now the D-H frames: the derived form seen from them
        self.dh_form = replace(form, aligned_in_dh=tuple(np.eye(4) for _ in form.kinds))
        self.reach_m = float(
            np.sum(np.abs(table.a_m))
            + np.sum(np.abs(table.d_m))
            + np.linalg.norm(self.tool_in_flange[:3, 3])
        )
        return table

    # --- building models -------------------------------------------------------------
    def link_transforms(self, offsets: DHOffsets | None = None) -> list[np.ndarray]:
        """The six D-H link transforms at q = 0, each shape (4, 4), optionally perturbed."""
        if self.dh is None:
            raise RobotError(f"{self.spec.source}: robot {self.name!r} has no six-row D-H table")
        table = self.dh if offsets is None else self.dh.perturbed(offsets)
        return [
            link_transform(table.alpha_rad[i], table.a_m[i], table.theta_rad[i], table.d_m[i])
            for i in range(N_JOINTS)
        ]

    def model_with_links(
        self, links: list[np.ndarray], tool_in_flange: np.ndarray | None = None
    ) -> pin.Model:
        """A copy of the model whose joints realise the given chain exactly.

        Args:
            links: n (4, 4) transforms, frame i-1 to frame i at q = 0, each followed by
                the joint's motion along its own z axis.
            tool_in_flange: (4, 4) tool frame in the last frame (default: the model's).

        Returns:
            The new model.
        """
        model = pin.Model(self.model)
        parent = self.base_in_world
        for i in range(self.n_joints):
            model.jointPlacements[i + 1] = _se3(parent @ links[i] @ self.dh_to_joint[i])
            parent = np.linalg.inv(self.dh_to_joint[i])
        if tool_in_flange is not None:
            frame = model.frames[self.tool_frame_id]
            frame.placement = _se3(np.linalg.inv(self.dh_to_joint[-1]) @ tool_in_flange)
            model.frames[self.tool_frame_id] = frame
        return model

    def model_with_offsets(self, offsets: DHOffsets) -> pin.Model:
        """A copy of the model with the D-H offsets applied to its joint placements."""
        return self.model_with_links(self.link_transforms(offsets))

    # --- kinematics ------------------------------------------------------------------
    def tool_pose(
        self,
        q: np.ndarray,
        offsets: DHOffsets | pin.Model | None = None,
        model: pin.Model | None = None,
    ) -> np.ndarray:
        """Pose of the tool frame in the base frame, by Pinocchio.

        Args:
            q: shape (n,) or (N, n), rad (m for prismatic joints).
            offsets: D-H offsets to apply (default: the nominal robot), or a model from
                :meth:`model_with_links` given in their place.
            model: a model from :meth:`model_with_links` (instead of ``offsets``).

        Returns:
            Shape (4, 4) or (N, 4, 4), translations in m.
        """
        if isinstance(offsets, pin.Model):
            offsets, model = None, offsets
        if model is None:
            model = self.model if offsets is None else self.model_with_offsets(offsets)
        data = self.data if model is self.model else model.createData()
        q = np.asarray(q, dtype=float)
        world_in_base = np.linalg.inv(self.base_in_world)
        poses = []
        for qi in np.atleast_2d(q):
            pin.forwardKinematics(model, data, qi)
            frame = pin.updateFramePlacement(model, data, self.tool_frame_id)
            poses.append(world_in_base @ frame.homogeneous)
        out = np.array(poses)
        return out[0] if q.ndim == 1 else out

    def tool_position(
        self,
        q: np.ndarray,
        offsets: DHOffsets | pin.Model | None = None,
        model: pin.Model | None = None,
    ) -> np.ndarray:
        """Tool position in the base frame, m: shape (3,) for q (n,), (N, 3) for (N, n)."""
        return self.tool_pose(q, offsets, model)[..., :3, 3]

    @property
    def approach_down(self) -> bool:
        """Whether a target puts the tool there pointing down (its z axis along −z).

        The ``[workcell]``'s ``approach = "down"`` (the paper's cell, the URs' files); no
        cell, or ``"any"``: the tool's origin on the target in any orientation.
        """
        return self.workcell is not None and self.workcell.approach == "down"

    def sample_configurations(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Shape (n, n_joints): configurations drawn uniformly within the sampling limits."""
        return rng.uniform(self.lower_rad, self.upper_rad, size=(n, self.n_joints))


#: The former name of :class:`Robot` (every arm is now one chain type).
SerialRobot = Robot


def _compare(derived: DHTable, typed: DHTable, spec: RobotSpec) -> None:
    """A typed ``[dh]`` table must be the derived one (one line naming the file if not)."""
    for column in _COLUMNS:
        gap = np.abs(getattr(derived, column) - getattr(typed, column))
        if np.any(gap > CHAIN_TOL_M):
            i = int(np.argmax(gap))
            raise RobotError(
                f"{spec.source}: the [dh] table does not reproduce {spec.urdf_path.name}: "
                f"{column}[{i}] is {getattr(typed, column)[i]:.6g}, derived from the URDF "
                f"{getattr(derived, column)[i]:.6g} (tolerance {CHAIN_TOL_M:g})"
            )
