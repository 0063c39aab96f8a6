"""How much healthy flights of one airframe differ from each other, before its baseline says.

The between-flight spread of the similarity, per axis (x, y, z), as a multiple of a baseline's
within-flight group spread (similarities have other scales at other image sizes and sample rates; the
ratio carries over), measured by ``bench/prior.py`` on every healthy flight held: each airframe's healthy
flights scored against baselines of its other healthy flights, real and simulated. A baseline of one
flight cannot measure it and uses these values; one of more flights pools its own leave-one-flight-out
estimate with them. The shipped prior is the measured one times PRIOR_MARGIN, chosen on the
leave-flights-out grid (docs/method.md): three airframes are few to learn how much flights differ.

A ratio alone fails where a flight is steadier within itself than real flights are: the simulated
400 Hz fleets hold a within spread at the 0.02 floor and differ between flights by 0.09-0.14, five to
seven times that, so a ratio prior called a third of their healthy flights suspect. BETWEEN_FLOOR is
the least between-flight spread a prior assumes, in similarity units at the shipped image sizes: the
real quad's z axis differs by 0.16 between flights, the simulated 400 Hz fleets by 0.09-0.14; 0.15 was
chosen on the leave-flights-out grid over simulated fleets 1-6 and checked on fleets 7-12.
Changing any of these changes verdicts: bump ENGINE_VERSION.
"""

from __future__ import annotations

MEASURED_PRIOR: tuple[float, float, float] = (1.61, 1.42, 2.14)
PRIOR_MARGIN = 1.25
BETWEEN_FLOOR = 0.15
BETWEEN_FLIGHT_PRIOR: tuple[float, float, float] = (
    MEASURED_PRIOR[0] * PRIOR_MARGIN, MEASURED_PRIOR[1] * PRIOR_MARGIN, MEASURED_PRIOR[2] * PRIOR_MARGIN)
