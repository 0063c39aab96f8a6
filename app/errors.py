"""The exception tree of propwatch.

    PropwatchError
     +-- LogFormatError      the bytes are not a readable flight log (HTTP 400, CLI exit 1)

Every error carries a one-line, human-readable reason; callers show ``str(err)`` as is.
"""


class PropwatchError(Exception):
    """Base of every error propwatch raises on purpose."""


class LogFormatError(PropwatchError):
    """The file is not a flight log propwatch can read, or is too damaged to yield any data."""
