"""The products a study's cell picks: payloads per pose and per trial, compliant joints.

A study config with ``[device] payload_kg`` (a mass or ``[low, high]``, kg) measures each
pose carrying a product of a mass drawn from it, and makes each trial at the targets
pick one too. ``[truth] compliance`` (rad/Nm) makes the true robot's joints twist under
gravity and the payload; ``[calibration] compliance = true`` fits the compliances with
the geometry (:func:`study.calibration.calibrate_compliant`), and compensation at A and B
then uses the payload of the pick. Static figures (errors at the targets without
repeatability noise) carry the heaviest product, ``high``.

The masses come from streams of their own (children 6 to 8 of the study's seed), so a
config without payloads draws exactly what it drew before.

Example:
    >>> from study.experiment import StudyConfig
    >>> from study.kinematics import load_robot
    >>> cell = PayloadCell(StudyConfig(), load_robot("ur5"))
    >>> cell.span, cell.static_kg, cell.draw(3)
    (None, 0.0, None)
"""

from __future__ import annotations

import numpy as np

from study.calibration import calibrate, calibrate_compliant
from study.compensation import compensate
from study.models import CompliantModel, with_payload
from study.simulation import draw_payloads

from ._payload_keys import payload_span

#: The children of the study's SeedSequence feeding the poses', trials' and workspace's masses.
PAYLOAD_STREAMS = (6, 7, 8)


class PayloadCell:
    """The payloads and compliances of one study (see the module docstring).

    Args:
        config: the :class:`study.experiment.StudyConfig`.
        robot: the nominal :class:`study.kinematics.Robot` (its payload centre of mass).
    """

    def __init__(self, config, robot):
        self.span = payload_span(config)
        self.compliant = bool(config.calibration.compliance)
        self.truth_compliance = config.truth.compliance
        self.com_in_tool_m = robot.spec.payload_com_in_tool_m
        children = np.random.SeedSequence(config.seed).spawn(max(PAYLOAD_STREAMS) + 1)
        self.rng = {
            name: np.random.default_rng(children[i])
            for name, i in zip(("poses", "trials", "workspace"), PAYLOAD_STREAMS, strict=True)
        }
        #: The mass of the static figures, kg: the heaviest product (0 without payloads).
        self.static_kg = 0.0 if self.span is None else float(self.span[1])

    def truth(self, truth):
        """The true robot, with the config's compliances (if any)."""
        if self.truth_compliance is None:
            return truth
        return truth.with_compliance(np.asarray(self.truth_compliance, float), self.com_in_tool_m)

    def draw(self, n: int, stream: str = "poses") -> np.ndarray | None:
        """Shape (n,): the masses of n picks, kg; None without payloads (nothing drawn)."""
        return None if self.span is None else draw_payloads(self.span, n, self.rng[stream])

    def trial_payload(self) -> float | None:
        """The mass of one trial's pick, kg; None without payloads (nothing drawn)."""
        drawn = self.draw(1, "trials")
        return None if drawn is None else float(drawn[0])

    def model(self, model):
        """The model to fit: ``model`` wrapped in a :class:`CompliantModel` when compliant."""
        return CompliantModel(model, self.com_in_tool_m) if self.compliant else model

    def fit(self, robot, measurements, settings, model):
        """Calibrate ``model`` (wrapped when compliant; compliances clipped at zero)."""
        if self.compliant:
            return calibrate_compliant(robot, measurements, settings, self.model(model), False)
        return calibrate(robot, measurements, settings, model=model, progress=False)

    def command(self, robot, result, pose, strategy: str, label: str, payload_kg=None):
        """The calibrated command at ``pose`` carrying ``payload_kg`` (default: static), rad."""
        mass = self.static_kg if payload_kg is None else payload_kg
        return compensate(robot, result.model, result.x, pose, strategy, label, mass)

    def trial(self, study, result, name: str, command: dict) -> tuple[dict, float | None]:
        """One trial at a target: where each command puts the true tool (3,), m, and the mass.

        The trial picks a product (its mass drawn, kg; None without payloads). A compliant
        calibration commands the joints for that mass; the nominal (conventional) and a
        rigid calibration's commands do not depend on it.
        """
        mass = self.trial_payload()
        q = {k: command[k] for k in ("calibrated", "conventional")}
        if mass is not None and self.compliant and result is not None:
            strategy = study.config.experiment.strategy
            q["calibrated"] = self.command(
                study.robot, result, command["pose"], strategy, f"target {name}", mass
            )
        load = 0.0 if mass is None else mass
        return {k: study.truth.tool_position(v, load) for k, v in q.items()}, mass

    def predicted(self, robot, result, q: np.ndarray, payload_kg) -> np.ndarray:
        """Shape (N, 3): the calibrated model's tool positions at q (N, 6) carrying payload_kg, m."""
        model = result.model
        if isinstance(model, CompliantModel):
            q = model.link_angles(with_payload(q, payload_kg), result.x)
        return robot.tool_position(q, model=model.pinocchio_model(result.x))

    def section(self) -> dict | None:
        """The report's ``payload`` section; None for a study without payload or compliance."""
        if self.span is None and self.truth_compliance is None and not self.compliant:
            return None
        return {
            "payload_kg": None if self.span is None else list(self.span),
            "static_payload_kg": self.static_kg,
            "truth_compliance_rad_per_nm": self.truth_compliance,
            "calibrated_compliance": self.compliant,
            "note": "each measured pose and each trial carries a product of a mass drawn "
            "uniformly from payload_kg; static figures carry static_payload_kg",
        }
