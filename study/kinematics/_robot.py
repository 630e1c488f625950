"""The robot: a Pinocchio model from a URDF, with its modified D-H table.

A robot description is a TOML file in ``robots/`` (or anywhere, by path)::

    name = "ur5"
    urdf = "example-robot-data:ur5"     # or a path relative to the TOML file
    base_frame = "base"                 # every position read or written is in this frame
    tool_frame = "tool0"
    [limits]                            # used to sample measurement configurations
    lower_rad = [...]                   # 6 values
    upper_rad = [...]
    [dh]                                # nominal modified D-H rows (alpha_{i-1}, a_{i-1}, theta_i, d_i)
    alpha_rad = [...]
    a_m = [...]
    theta_rad = [...]
    d_m = [...]
    [payload]                           # optional: where a carried product's mass sits
    com_in_tool_mm = [0.0, 0.0, 50.0]   # its centre of mass in the tool frame (default origin)
    [workcell]                          # optional: the mounting plane, a tracker (_workcell.py)
    plane_height_m = 0.0

Loading finds, once, the constant transform between each D-H frame and its URDF joint
frame (``dh_to_joint``), and checks that the D-H chain reproduces the URDF's tool frame.
Any chain of six link transforms (perturbed D-H, a factory calibration, the complete
model) then becomes a Pinocchio model by rewriting the joint placements.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> robot = load_robot("ur5")
    >>> robot.tool_position(np.zeros(6)).round(5)
    array([-0.81725, -0.19145, -0.00549])
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from study.errors import ConfigError, RobotError
from study.resources import robots_dir
from study.validation import check_keys, check_type

from ._chain import frame_poses, link_transform
from ._dh import N_JOINTS, DHOffsets, DHTable
from ._urdf import check_urdf
from ._workcell import Workcell, read_workcell

CHAIN_TOL_M = 1e-7


@dataclass(frozen=True)
class RobotSpec:
    """What a ``robots/*.toml`` file says, validated."""

    name: str
    urdf_path: Path
    package_dirs: tuple[Path, ...]
    base_frame: str
    tool_frame: str
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    dh: DHTable
    source: Path
    payload_com_in_tool_m: np.ndarray | None = None
    workcell: Workcell | None = None


_SPEC_KEYS = {
    "name",
    "urdf",
    "base_frame",
    "tool_frame",
    "limits",
    "dh",
    "description",
    "payload",
    "workcell",
}


def _payload_com(raw: dict, path: Path) -> np.ndarray | None:
    """The optional ``[payload] com_in_tool_mm = [x, y, z]``, as (3,) m."""
    payload = raw.get("payload")
    if payload is None:
        return None
    if not isinstance(payload, dict):
        raise ConfigError(f"{path}: key 'payload' must be a table [payload]")
    check_keys(payload, {"com_in_tool_mm"}, f"{path} [payload]")
    return _floats(payload, "com_in_tool_mm", f"{path} [payload]", 3) * 1e-3


def available_robots() -> list[str]:
    """The names of the robot descriptions in ``robots/``, sorted."""
    return sorted(p.stem for p in robots_dir().glob("*.toml"))


def _resolve_spec_path(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    path = Path(text)
    if path.suffix == ".toml" or path.is_file() or "/" in text:
        if not path.is_file():
            raise ConfigError(f"{path}: robot description file not found")
        return path
    candidate = robots_dir() / f"{text}.toml"
    if not candidate.is_file():
        names = available_robots()
        raise ConfigError(f"robot {text!r} not found: available robots are {', '.join(names)}")
    return candidate


def _urdf_location(value: str, spec_path: Path) -> tuple[Path, tuple[Path, ...]]:
    if value.startswith("example-robot-data:"):
        import example_robot_data
        from example_robot_data.robots_loader import ROBOTS

        key = value.split(":", 1)[1]
        if key not in ROBOTS:
            raise ConfigError(f"{spec_path}: key 'urdf': example-robot-data has no robot {key!r}")
        loader = ROBOTS[key]
        relative = Path(loader.path) / loader.urdf_subpath / loader.urdf_filename
        model_path = Path(example_robot_data.getModelPath(str(relative)))
        return model_path / relative, (model_path, model_path.parent.parent)
    path = (spec_path.parent / value).resolve()
    return path, (path.parent, path.parent.parent)


def _floats(table: dict, key: str, where: str, n: int = N_JOINTS) -> np.ndarray:
    value = table.get(key)
    if (
        not isinstance(value, list)
        or len(value) != n
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        raise ConfigError(f"{where}: key {key!r} must be a list of {n} numbers, found {value!r}")
    return np.array(value, dtype=float)


def read_spec(name_or_path: str | Path) -> RobotSpec:
    """Read and validate a robot description (a name in ``robots/`` or a TOML path)."""
    path = _resolve_spec_path(name_or_path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None
    check_keys(raw, _SPEC_KEYS, str(path))
    for key in ("name", "urdf", "base_frame", "tool_frame"):
        check_type(key, raw.get(key), str, str(path))
    limits, dh = raw.get("limits"), raw.get("dh")
    if not isinstance(limits, dict) or not isinstance(dh, dict):
        raise ConfigError(f"{path}: tables [limits] and [dh] are required")
    check_keys(limits, {"lower_rad", "upper_rad"}, f"{path} [limits]")
    check_keys(dh, {"alpha_rad", "a_m", "theta_rad", "d_m"}, f"{path} [dh]")
    lower = _floats(limits, "lower_rad", f"{path} [limits]")
    upper = _floats(limits, "upper_rad", f"{path} [limits]")
    if np.any(lower >= upper):
        raise ConfigError(f"{path} [limits]: lower_rad must be below upper_rad for every joint")
    table = DHTable(
        *(_floats(dh, k, f"{path} [dh]") for k in ("alpha_rad", "a_m", "theta_rad", "d_m"))
    )
    urdf_path, package_dirs = _urdf_location(raw["urdf"], path)
    return RobotSpec(
        raw["name"],
        urdf_path,
        package_dirs,
        raw["base_frame"],
        raw["tool_frame"],
        lower,
        upper,
        table,
        path,
        _payload_com(raw, path),
        read_workcell(raw, path),
    )


def _se3(matrix: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(matrix[:3, :3]), np.ascontiguousarray(matrix[:3, 3]))


class Robot:
    """A 6R arm: its Pinocchio model, D-H table, frames and the maps between them.

    Positions are in m, in the base frame ``base_frame``; angles in rad.

    Args:
        spec: the validated description (see :func:`read_spec`).

    Raises:
        RobotError: the URDF is not a 6R serial arm, a frame is missing, or the [dh]
            table does not reproduce the URDF's tool frame.
    """

    #: Whether the robot has collision meshes (its URDF's): self-collision, plane, sight.
    has_collision_model: bool = True
    #: The joints, all revolute (as a :class:`~study.kinematics.SerialRobot` declares them).
    n_joints: int = N_JOINTS
    joint_kinds: tuple[str, ...] = ("revolute",) * N_JOINTS

    def __init__(self, spec: RobotSpec):
        self.spec = spec
        self.workcell: Workcell | None = spec.workcell
        self.name = spec.name
        self.dh = spec.dh
        self.lower_rad = spec.lower_rad
        self.upper_rad = spec.upper_rad
        check_urdf(spec.urdf_path, spec.package_dirs)
        try:
            self.model = pin.buildModelFromUrdf(str(spec.urdf_path))
        except (RuntimeError, ValueError) as error:
            raise RobotError(
                f"{spec.urdf_path}: Pinocchio cannot read this URDF: {error}"
            ) from None
        model = self.model
        if model.nq != N_JOINTS or model.njoints != N_JOINTS + 1:
            raise RobotError(
                f"{spec.urdf_path}: expected a 6-joint serial arm, found nq = {model.nq}"
            )
        for i in range(1, N_JOINTS + 1):
            if model.parents[i] != i - 1 or "R" not in model.joints[i].shortname():
                raise RobotError(
                    f"{spec.urdf_path}: joint {model.names[i]!r} is not a revolute joint of a serial chain"
                )
        frame_names = [f.name for f in model.frames]
        for key in ("base_frame", "tool_frame"):
            name = getattr(spec, key)
            if not model.existFrame(name):
                raise RobotError(
                    f"{spec.source}: key {key!r}: frame {name!r} is not in {spec.urdf_path.name}; "
                    f"frames are {', '.join(frame_names)}"
                )
        self.base_frame, self.tool_frame = spec.base_frame, spec.tool_frame
        self.tool_frame_id = model.getFrameId(spec.tool_frame)
        if model.frames[self.tool_frame_id].parentJoint != N_JOINTS:
            raise RobotError(
                f"{spec.source}: tool frame {spec.tool_frame!r} is not on the last joint"
            )
        self.joint_names = list(model.names[1:])
        self.data = model.createData()
        q0 = np.zeros(N_JOINTS)
        pin.framesForwardKinematics(model, self.data, q0)
        self.base_in_world = self.data.oMf[model.getFrameId(spec.base_frame)].homogeneous
        world_in_base = np.linalg.inv(self.base_in_world)
        poses = frame_poses(self.dh, q0)
        # dh_to_joint[i]: URDF joint frame i+1 seen from D-H frame i+1 (constant: both ride on link i+1).
        self.dh_to_joint = [
            np.linalg.inv(poses[i]) @ world_in_base @ self.data.oMi[i + 1].homogeneous
            for i in range(N_JOINTS)
        ]
        self.tool_in_flange = (
            self.dh_to_joint[-1] @ model.frames[self.tool_frame_id].placement.homogeneous
        )
        self._check_chain()

    def _check_chain(self) -> None:
        rng = np.random.default_rng(0)
        q = rng.uniform(self.lower_rad, self.upper_rad, size=(5, N_JOINTS))
        from_urdf = self.tool_position(q)
        from_dh = np.array([frame_poses(self.dh, qi)[-1] @ self.tool_in_flange for qi in q])[
            :, :3, 3
        ]
        gap = np.max(np.linalg.norm(from_urdf - from_dh, axis=1))
        if not gap < CHAIN_TOL_M:
            raise RobotError(
                f"{self.spec.source}: the [dh] table does not reproduce {self.spec.urdf_path.name}'s "
                f"{self.tool_frame!r}: off by {gap * 1e3:.3f} mm; expected under {CHAIN_TOL_M * 1e3:g} mm"
            )

    @cached_property
    def reach_m(self) -> float:
        """An upper bound of the distance from the base origin to the tool, m."""
        return float(
            np.sum(np.abs(self.dh.a_m))
            + np.sum(np.abs(self.dh.d_m))
            + np.linalg.norm(self.tool_in_flange[:3, 3])
        )

    @cached_property
    def nominal_links(self) -> list[np.ndarray]:
        """The six D-H links (4, 4) at q = 0: the chain :meth:`model_with_links` realises."""
        return self.link_transforms()

    # --- building models -------------------------------------------------------------
    def link_transforms(self, offsets: DHOffsets | None = None) -> list[np.ndarray]:
        """The six D-H link transforms at q = 0, each shape (4, 4), optionally perturbed."""
        table = self.dh if offsets is None else self.dh.perturbed(offsets)
        return [
            link_transform(table.alpha_rad[i], table.a_m[i], table.theta_rad[i], table.d_m[i])
            for i in range(N_JOINTS)
        ]

    def model_with_links(
        self, links: list[np.ndarray], tool_in_flange: np.ndarray | None = None
    ) -> pin.Model:
        """A copy of the Pinocchio model whose joints realise the given chain exactly.

        Args:
            links: six (4, 4) transforms, D-H frame i-1 to D-H frame i at q = 0, each
                followed by a rotation q_i about its own z axis.
            tool_in_flange: (4, 4) tool frame in D-H frame 6 (default: the URDF's).

        Returns:
            The new model.
        """
        model = pin.Model(self.model)
        parent_from_dh = self.base_in_world
        for i in range(N_JOINTS):
            placement = parent_from_dh @ links[i] @ self.dh_to_joint[i]
            model.jointPlacements[i + 1] = _se3(placement)
            parent_from_dh = np.linalg.inv(self.dh_to_joint[i])
        if tool_in_flange is not None:
            frame = model.frames[self.tool_frame_id]
            frame.placement = _se3(np.linalg.inv(self.dh_to_joint[-1]) @ tool_in_flange)
            model.frames[self.tool_frame_id] = frame
        return model

    def model_with_offsets(self, offsets: DHOffsets) -> pin.Model:
        """A copy of the Pinocchio model with the D-H offsets applied to its joint placements."""
        return self.model_with_links(self.link_transforms(offsets))

    # --- kinematics ------------------------------------------------------------------
    def tool_pose(
        self, q: np.ndarray, offsets: DHOffsets | None = None, model: pin.Model | None = None
    ) -> np.ndarray:
        """Pose of the tool frame in the base frame, by Pinocchio.

        Args:
            q: shape (6,) or (N, 6), rad.
            offsets: D-H offsets to apply (default: the nominal robot).
            model: a model from :meth:`model_with_links` (instead of ``offsets``).

        Returns:
            Shape (4, 4) or (N, 4, 4), translations in m.
        """
        if model is None:
            model = self.model if offsets is None else self.model_with_offsets(offsets)
        data = model.createData() if model is not self.model else self.data
        q = np.asarray(q, dtype=float)
        single = q.ndim == 1
        world_in_base = np.linalg.inv(self.base_in_world)
        poses = []
        for qi in np.atleast_2d(q):
            pin.forwardKinematics(model, data, qi)
            poses.append(
                world_in_base
                @ pin.updateFramePlacement(model, data, self.tool_frame_id).homogeneous
            )
        out = np.array(poses)
        return out[0] if single else out

    def tool_position(
        self, q: np.ndarray, offsets: DHOffsets | None = None, model: pin.Model | None = None
    ) -> np.ndarray:
        """Tool position in the base frame, m: shape (3,) for q of shape (6,), (N, 3) for (N, 6)."""
        return self.tool_pose(q, offsets, model)[..., :3, 3]

    def sample_configurations(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Shape (n, 6): configurations drawn uniformly within the sampling limits, rad."""
        return rng.uniform(self.lower_rad, self.upper_rad, size=(n, N_JOINTS))


_CACHE: dict[str, Robot] = {}


def load_robot(name_or_path: str | Path = "ur5") -> Robot:
    """Load a robot by name (``robots/<name>.toml``) or by the path of such a file."""
    spec_path = _resolve_spec_path(name_or_path).resolve()
    key = str(spec_path)
    if key not in _CACHE:
        from ._dhtable import TableRobot, is_table_description, read_table_spec
        from ._serial import SerialRobot, is_serial_description, read_serial_spec

        if is_serial_description(spec_path):  # a [chain] table: any serial arm (no D-H)
            raw = tomllib.loads(spec_path.read_text(encoding="utf-8"))
            spec = read_serial_spec(spec_path, raw, _urdf_location, _payload_com(raw, spec_path))
            _CACHE[key] = SerialRobot(spec)  # type: ignore[assignment]
        elif is_table_description(raw := tomllib.loads(spec_path.read_text(encoding="utf-8"))):
            # a [dh_table]: the model built from the table, no URDF
            table = read_table_spec(spec_path, raw, _payload_com(raw, spec_path))
            _CACHE[key] = TableRobot(table)  # type: ignore[assignment]
        else:
            _CACHE[key] = Robot(read_spec(spec_path))
    return _CACHE[key]
