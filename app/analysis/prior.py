"""How much healthy flights of one airframe differ from each other, before its baseline says.

The between-flight spread of the similarity, per axis (x, y, z), as a multiple of a baseline's
within-flight group spread (similarities have other scales at other image sizes and sample rates; the
ratio carries over), measured by ``bench/prior.py`` on every healthy flight held: each airframe's healthy
flights scored against baselines of its other healthy flights, real and simulated. A baseline of one
flight cannot measure it and uses these values; one of more flights pools its own leave-one-flight-out
estimate with them. The shipped prior is the measured one times PRIOR_MARGIN, chosen on the
leave-flights-out grid (docs/method.md): three airframes are few to learn how much flights differ.
Changing either changes verdicts: bump ENGINE_VERSION.
"""

from __future__ import annotations

MEASURED_PRIOR: tuple[float, float, float] = (1.61, 1.42, 2.14)
PRIOR_MARGIN = 1.25
BETWEEN_FLIGHT_PRIOR: tuple[float, float, float] = (
    MEASURED_PRIOR[0] * PRIOR_MARGIN, MEASURED_PRIOR[1] * PRIOR_MARGIN, MEASURED_PRIOR[2] * PRIOR_MARGIN)
