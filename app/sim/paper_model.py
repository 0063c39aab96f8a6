"""The paper's own hover model (Section 4, eq 17 with Table 1), as an accelerometer signal.

    a_x = alpha_1 f_d / m + beta S_a
    a_y = alpha_1 f_d / m + beta S_a
    a_z = (sum_i K_f omega_i^2 + alpha_2 f_d) / m + beta S_a - g

with m = 1.5 kg, K_f = 1e-6 N/(rad/s)^2, alpha_1 = 0.02, alpha_2 = 0.08, beta = 0.0039 healthy and
alpha_1 = 0.03, alpha_2 = 0.12 faulty. S_a and f_d are drawn anew at every sample from a normal
distribution kept within +-2, and within +-5 at the 100th sample of each hover. Readings are the
accelerometer's (specific force, FRD): a_z + g with the sign of ArduPilot's z axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
MASS_KG, KF = 1.5, 1e-6
BETA = 0.0039
HEALTHY_ALPHAS, FAULTY_ALPHAS = (0.02, 0.08), (0.03, 0.12)  # the text gives 0.012: a typo, it must grow
LIMIT, SPIKE_LIMIT, SPIKE_STEP = 2.0, 5.0, 100
BOUNDED_VARIANCE = 0.7737  # variance of a unit normal kept within +-2


def bounded_normal(rng: np.random.Generator, shape: tuple[int, ...], sigma: float, limit: float) -> F64:
    """Normal samples kept within +-limit by drawing the ones outside again."""
    out = rng.normal(0.0, sigma, shape)
    while (bad := np.abs(out) > limit).any():
        out[bad] = rng.normal(0.0, sigma, int(bad.sum()))
    return out


@dataclass(frozen=True)
class PaperModel:
    faulty: bool

    def variance(self) -> F64:
        """Per-axis variance of the model's noise terms (what VIBE reports while it flies)."""
        alpha_1, alpha_2 = FAULTY_ALPHAS if self.faulty else HEALTHY_ALPHAS
        f_d = np.array([alpha_1, alpha_1, alpha_2]) / MASS_KG
        out: F64 = (f_d**2 + BETA**2) * BOUNDED_VARIANCE
        return out

    def accel(self, rng: np.random.Generator, t_s: F64, thrust_n: F64, hover_starts_s: tuple[float, ...]
              ) -> F64:
        """(n, 3) accelerometer readings at ``t_s`` for the rotors' total thrust ``thrust_n``."""
        n = t_s.size
        s_a, f_d = bounded_normal(rng, (n, 3), 1.0, LIMIT), bounded_normal(rng, (n, 3), 1.0, LIMIT)
        spikes = np.searchsorted(t_s, hover_starts_s) + SPIKE_STEP - 1
        spikes = spikes[spikes < n]
        s_a[spikes] = bounded_normal(rng, (spikes.size, 3), SPIKE_LIMIT / 2, SPIKE_LIMIT)
        f_d[spikes] = bounded_normal(rng, (spikes.size, 3), SPIKE_LIMIT / 2, SPIKE_LIMIT)
        alpha_1, alpha_2 = FAULTY_ALPHAS if self.faulty else HEALTHY_ALPHAS
        out = np.empty((n, 3))
        out[:, :2] = alpha_1 * f_d[:, :2] / MASS_KG + BETA * s_a[:, :2]
        out[:, 2] = -(thrust_n + alpha_2 * f_d[:, 2]) / MASS_KG - BETA * s_a[:, 2]
        return out
