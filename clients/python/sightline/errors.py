"""Exceptions of the Sightline client: one per gRPC status a caller may want to handle.

Every exception carries the status code (``code``, a ``grpc.StatusCode``, or None for errors found
by the client itself), the server's message (``details``) and the RPC that failed (``rpc``).
"""

import grpc


class SightlineError(Exception):
    """A call to the Sightline server failed."""

    def __init__(self, rpc, code, details):
        self.rpc = rpc
        self.code = code
        self.details = details
        status = f" ({code.name})" if code is not None else ""
        super().__init__(f"{rpc}: {details}{status}")


class NotFound(SightlineError, LookupError):
    """NOT_FOUND: no session of that name."""


class Unavailable(SightlineError, ConnectionError):
    """UNAVAILABLE: the server cannot be reached, or it failed to store or send."""


class DeadlineExceeded(SightlineError, TimeoutError):
    """DEADLINE_EXCEEDED: the client's deadline, or the server's query budget, ran out."""


class InvalidArgument(SightlineError, ValueError):
    """INVALID_ARGUMENT: e.g. a bad box or decimation factor."""


class OutOfRange(SightlineError, ValueError):
    """OUT_OF_RANGE: e.g. a time outside the session's poses."""


class FailedPrecondition(SightlineError):
    """FAILED_PRECONDITION: e.g. subscribing to a closed session."""


class ResourceExhausted(SightlineError):
    """RESOURCE_EXHAUSTED: the server is busy; retry later."""


class ProtocolError(SightlineError):
    """The server's answer broke the protocol (e.g. a mesh stream without its last chunk)."""

    def __init__(self, rpc, details):
        super().__init__(rpc, None, details)


_BY_CODE = {
    grpc.StatusCode.NOT_FOUND: NotFound,
    grpc.StatusCode.UNAVAILABLE: Unavailable,
    grpc.StatusCode.DEADLINE_EXCEEDED: DeadlineExceeded,
    grpc.StatusCode.INVALID_ARGUMENT: InvalidArgument,
    grpc.StatusCode.OUT_OF_RANGE: OutOfRange,
    grpc.StatusCode.FAILED_PRECONDITION: FailedPrecondition,
    grpc.StatusCode.RESOURCE_EXHAUSTED: ResourceExhausted,
}


def from_rpc_error(rpc, error, address=None):
    """The SightlineError for a grpc.RpcError raised by ``rpc``."""
    code = error.code() if hasattr(error, "code") else grpc.StatusCode.UNKNOWN
    details = (error.details() if hasattr(error, "details") else None) or str(error)
    if code == grpc.StatusCode.UNAVAILABLE and address:
        details = f"server {address}: {details}"
    return _BY_CODE.get(code, SightlineError)(rpc, code, details)
