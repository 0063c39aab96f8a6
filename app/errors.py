"""The exception tree of propwatch.

    PropwatchError
     +-- LogFormatError      the bytes are not a readable flight log (HTTP 400, CLI exit 1)
     +-- SimulationError     a flight the simulator cannot fly or write as asked (CLI exit 1)
     +-- AnalysisError       healthy flights that make no usable baseline (HTTP 422, CLI exit 1)

Every error carries a one-line, human-readable reason; callers show ``str(err)`` as is.
"""


class PropwatchError(Exception):
    """Base of every error propwatch raises on purpose."""


class LogFormatError(PropwatchError):
    """The file is not a flight log propwatch can read, or is too damaged to yield any data."""


class SimulationError(PropwatchError):
    """Simulator settings that describe no flyable flight (too short, cannot hover, out of range)."""


class AnalysisError(PropwatchError):
    """The analysis cannot be done as asked, e.g. baseline flights with too little hover."""
