"""Poses for compliance: candidates measured carrying payloads, targets carrying the task's.

A compliant model (:class:`study.models.CompliantModel`) takes poses with their payload,
q of shape (N, 7). Its Jacobian columns for the compliances are ∂P/∂q · (−diag g(q, m)):
a pose loads the joints more, and differently, with a heavier product, so the same joint
angles measured at 0 kg and at 5 kg are two candidates that tell different things. The
targets carry the task's payload: the criterion is then the predicted error at A and B
with the product the cell carries there (Klimchik and Pashkevich's test-pose criterion
under the task's load).

Example:
    >>> import numpy as np
    >>> from study.kinematics import load_robot
    >>> from study.models import CompliantModel, Parameterization
    >>> model = CompliantModel(Parameterization(load_robot("ur5"), "complete"))
    >>> candidates, targets = loaded_poses(model, np.zeros((4, 6)), np.zeros((2, 6)), (0.0, 5.0), 5.0)
    >>> candidates.shape, candidates[:, 6].tolist(), targets[:, 6].tolist()
    ((8, 7), [0.0, 0.0, 0.0, 0.0, 5.0, 5.0, 5.0, 5.0], [5.0, 5.0])
"""

from __future__ import annotations

import math

import numpy as np

from study.errors import ConfigError
from study.models import WithInputs


def loaded_poses(
    model, candidates_q: np.ndarray, targets_q: np.ndarray, payloads_kg=None, target_kg=0.0
) -> tuple[np.ndarray, np.ndarray]:
    """The candidates and targets a model takes: with payload columns for a compliant one.

    Args:
        model: the model planned for; a compliant one has ``inputs(q, payload_kg)``.
        candidates_q: shape (C, 6), rad.
        targets_q: shape (T, 6), rad.
        payloads_kg: the masses each candidate may carry, kg (None: 0 only).
        target_kg: the mass carried at the targets, kg.

    Returns:
        ``(candidates, targets)``: (C·M, 7) (each pose at each of the M masses, mass by
        mass) and (T, 7) for a compliant model; the inputs unchanged for any other.

    Raises:
        ConfigError: payloads for a rigid model, or a mass that is negative or not finite.
    """
    masses = [0.0] if payloads_kg is None else [float(m) for m in payloads_kg]
    if not isinstance(model, WithInputs):
        if payloads_kg is not None or target_kg:
            raise ConfigError("payloads: the model is rigid; plan with a CompliantModel")
        return candidates_q, targets_q
    for mass in [*masses, float(target_kg)]:
        if not (math.isfinite(mass) and mass >= 0):
            raise ConfigError(f"payload {mass!r} kg: expected a mass >= 0 kg")
    if not masses:
        raise ConfigError("payloads: expected at least one mass, kg")
    candidates = np.concatenate([model.inputs(candidates_q, m) for m in masses])
    return candidates, model.inputs(targets_q, target_kg)
