"""How much healthy flights of one airframe differ from each other, before its baseline says.

The between-flight spread of the similarity, per axis (x, y, z), as a multiple of a baseline's
within-flight group spread (similarities have other scales at other image sizes and sample rates; the
ratio carries over), measured by ``bench/prior.py`` on every healthy flight held: each airframe's healthy
flights scored against baselines of its other healthy flights, real and simulated. A baseline of one
flight cannot measure it and uses these values; one of more flights pools its own leave-one-flight-out
estimate with them. Changing them changes verdicts: bump ENGINE_VERSION.
"""

from __future__ import annotations

BETWEEN_FLIGHT_PRIOR: tuple[float, float, float] = (2.32, 1.72, 1.96)
