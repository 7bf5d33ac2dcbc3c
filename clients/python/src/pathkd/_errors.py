"""Exceptions: one :class:`Error` subclass per ``ErrorCode`` of the wire schema."""

from __future__ import annotations

from typing import Dict, Optional, Type

from .wire.ErrorCode import ErrorCode as _WireCode


class Error(Exception):
    """An ``Error`` reply from pathkd-server (or a limit the client enforces for it).

    Attributes:
        code: the wire ``ErrorCode`` number.
        code_name: its name in the schema (``"InvalidArgument"``, ...).
        message: the server's message; it names the offending element.
        element: the offending element's index as the message says (a mesh, vertex,
            index, ray, transform element, limit, length, scene id, frame number or
            message type; see the README), or -1 when there is none.
        request_id: the request id the reply carried (None for a client-side refusal).
    """

    code: int = -1
    code_name: str = "Unknown"

    def __init__(
        self,
        message: str,
        element: int = -1,
        request_id: Optional[int] = None,
        code: Optional[int] = None,
    ) -> None:
        super().__init__(message)
        if code is not None:
            self.code = code
            self.code_name = _CODE_NAMES.get(code, f"code {code}")
        self.message = message
        self.element = element
        self.request_id = request_id

    def __str__(self) -> str:
        text = f"{self.code_name} ({self.code}): {self.message}"
        if self.element != -1:
            text += f" [element {self.element}]"
        return text

    def __reduce__(self):  # picklable (multiprocessing, concurrent.futures)
        return (_rebuild, (self.code, self.message, self.element, self.request_id))


def _rebuild(code: int, message: str, element: int, request_id: Optional[int]) -> Error:
    return error_for(code, message, element, request_id)


class InvalidArgument(Error):
    """NaN/Inf or out-of-range values, counts that do not match, frame order, ..."""

    code = _WireCode.InvalidArgument
    code_name = "InvalidArgument"


class LimitExceeded(Error):
    """A documented limit (``Welcome.limits``, the engine's ceilings) was exceeded."""

    code = _WireCode.LimitExceeded
    code_name = "LimitExceeded"


class DeviceError(Error):
    """The OpenCL build or trace failed on the server."""

    code = _WireCode.DeviceError
    code_name = "DeviceError"


class NotFound(Error):
    """No such scene on this connection (scenes of other connections included)."""

    code = _WireCode.NotFound
    code_name = "NotFound"


class IoError(Error):
    """Engine code 5; the server never sends it."""

    code = _WireCode.IoError
    code_name = "IoError"


class ParseError(Error):
    """Engine code 6; the server never sends it."""

    code = _WireCode.ParseError
    code_name = "ParseError"


class MalformedMessage(Error):
    """The FlatBuffers verifier refused a request body; the connection stays open."""

    code = _WireCode.MalformedMessage
    code_name = "MalformedMessage"


class UnknownMessage(Error):
    """A message type that is not a request; the connection stays open."""

    code = _WireCode.UnknownMessage
    code_name = "UnknownMessage"


class BadFrame(Error):
    """A length prefix below 8 or above the limit; the server closes the connection."""

    code = _WireCode.BadFrame
    code_name = "BadFrame"


class HelloRequired(Error):
    """A request before Hello; the server closes the connection."""

    code = _WireCode.HelloRequired
    code_name = "HelloRequired"


class Unauthorized(Error):
    """Wrong or missing auth token; the server closes the connection."""

    code = _WireCode.Unauthorized
    code_name = "Unauthorized"


class ProtocolMismatch(Error):
    """Hello.protocol_version unsupported; the server closes the connection."""

    code = _WireCode.ProtocolMismatch
    code_name = "ProtocolMismatch"


class ShuttingDown(Error):
    """Reserved: the server stopping (the server does not send it today)."""

    code = _WireCode.ShuttingDown
    code_name = "ShuttingDown"


class FrameUnavailable(Error):
    """TraceRays.min_frame will never be built (never requested, or its build failed)."""

    code = _WireCode.FrameUnavailable
    code_name = "FrameUnavailable"


ERROR_CLASSES: Dict[int, Type[Error]] = {
    cls.code: cls
    for cls in (
        InvalidArgument,
        LimitExceeded,
        DeviceError,
        NotFound,
        IoError,
        ParseError,
        MalformedMessage,
        UnknownMessage,
        BadFrame,
        HelloRequired,
        Unauthorized,
        ProtocolMismatch,
        ShuttingDown,
        FrameUnavailable,
    )
}

_CODE_NAMES: Dict[int, str] = {
    value: name
    for name, value in vars(_WireCode).items()
    if not name.startswith("_") and isinstance(value, int)
}


def error_for(code: int, message: str, element: int = -1, request_id: Optional[int] = None) -> Error:
    """The exception for an Error reply: its code's class, or :class:`Error` for a code
    this client does not know (a newer server)."""
    cls = ERROR_CLASSES.get(code)
    if cls is None:
        return Error(message, element, request_id, code=code)
    return cls(message, element, request_id)


class ConnectionClosed(ConnectionError):
    """The connection to the server is closed (by either side); pending and later
    requests on it fail with this."""


class ProtocolError(Exception):
    """The server sent something this client cannot read (a reply out of order, a
    truncated or inconsistent buffer). The connection is closed."""
