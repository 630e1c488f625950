"""The simulated measuring device: noise, orientation noise, gross outliers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin


@dataclass(frozen=True)
class MeasuringDevice:
    """A position (and optionally orientation) sensor with Gaussian noise and gross outliers.

    Attributes:
        noise_m: sigma per axis of position noise, m.
        orientation_noise_rad: sigma of a small random rotation, rad (0: no orientation).
        outlier_fraction: fraction of rows that get a gross error.
        outlier_m: size of a gross error, m (random direction).
    """

    noise_m: float = 2e-5
    orientation_noise_rad: float = 0.0
    outlier_fraction: float = 0.0
    outlier_m: float = 5e-3

    def measure(
        self, tool_in_base: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Measure poses (N, 4, 4).

        Returns:
            positions (N, 3) m, rotations (N, 3, 3), and the indices of the outlier rows.
        """
        n = tool_in_base.shape[0]
        positions = tool_in_base[:, :3, 3] + rng.normal(0.0, self.noise_m, (n, 3))
        n_out = int(round(self.outlier_fraction * n))
        outliers = np.sort(rng.choice(n, size=n_out, replace=False)) if n_out else np.zeros(0, int)
        direction = rng.normal(size=(n_out, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        positions[outliers] += self.outlier_m * direction
        rotations = tool_in_base[:, :3, :3].copy()
        if self.orientation_noise_rad > 0:
            for k in range(n):
                rotations[k] = rotations[k] @ pin.exp3(
                    rng.normal(0.0, self.orientation_noise_rad, 3)
                )
        return positions, rotations, outliers
