"""The exception tree of propwatch.

    PropwatchError
     +-- LogFormatError      the bytes are not a readable flight log (HTTP 400, CLI exit 1)
     +-- SimulationError     a flight the simulator cannot fly or write as asked (CLI exit 1)
     +-- AnalysisError       healthy flights that make no usable baseline (HTTP 422, CLI exit 1)
     +-- InputError          a request that cannot be honoured as given: bad name, bad field (HTTP 400)
     +-- UploadTooLargeError an upload over the configured limit (HTTP 413)
     +-- NotFoundError       no such log, airframe, user or token (HTTP 404)
     +-- ConflictError       the request clashes with what is stored, e.g. a taken name (HTTP 409)
     +-- AuthError           no valid credentials (HTTP 401)
     +-- ForbiddenError      valid credentials, but the role may not do this (HTTP 403)
     +-- DiskFullError       the data dir's disk has no room for the file (HTTP 507)
     +-- StoreUnavailableError the object store (S3) cannot be reached or refuses us (HTTP 503)

Every error carries a one-line, human-readable reason; callers show ``str(err)`` as is.
``app.web.errors`` is the one place that maps them to HTTP statuses.
"""


class PropwatchError(Exception):
    """Base of every error propwatch raises on purpose."""


class LogFormatError(PropwatchError):
    """The file is not a flight log propwatch can read, or is too damaged to yield any data."""


class SimulationError(PropwatchError):
    """Simulator settings that describe no flyable flight (too short, cannot hover, out of range)."""


class AnalysisError(PropwatchError):
    """The analysis cannot be done as asked, e.g. baseline flights with too little hover."""


class InputError(PropwatchError):
    """A value given by a user or script that propwatch will not store or act on."""


class UploadTooLargeError(PropwatchError):
    """An upload larger than ``Settings.max_upload_bytes``."""


class NotFoundError(PropwatchError):
    """The thing asked for does not exist (or is not visible to the caller)."""


class ConflictError(PropwatchError):
    """The request clashes with stored state."""


class AuthError(PropwatchError):
    """Missing, wrong, expired or revoked credentials."""


class ForbiddenError(PropwatchError):
    """The caller's role does not allow this."""


class DiskFullError(PropwatchError):
    """The data dir's disk is full: the file was not stored, and nothing else was either."""

    MESSAGE = "the server's disk is full: nothing was stored; reads still work, try writing again later"

    def __init__(self) -> None:
        super().__init__(self.MESSAGE)


class StoreUnavailableError(PropwatchError):
    """The object store that keeps the logs and pictures cannot be reached, or refuses our credentials."""
