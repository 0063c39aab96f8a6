"""FlightLog -> numbers and images. numpy/OpenCV only; no web or database imports."""

# Bumped whenever a change can move a similarity or a verdict: stored results name the engine that
# made them, so old results stay explainable and can be recomputed.
ENGINE_VERSION = "0.5"
