"""The socket: requests written in order, replies read by one thread and matched in order.

The server answers every request with exactly one reply, in request order. Each request
appends (request id, future, decoder) to a queue while the send lock is held, so the
queue order is the order on the wire; the reader thread takes the queue's head for each
reply. Reading never waits for the caller, so the server's flow control (it stops
reading after ``max_pipelined_requests`` unanswered requests) can never deadlock a
client that pipelines many requests.
"""

from __future__ import annotations

import collections
import socket
import struct
import threading
import weakref
from concurrent.futures import Future
from typing import Callable, Deque, List, Optional, Sequence, Tuple, TypeVar, Union

import numpy as np

from . import _errors
from ._codec import Reply

T = TypeVar("T")
Decoder = Callable[[Reply], T]
Address = Union[str, Tuple[str, int]]

#: Largest reply this client accepts (the wire's uint32 length prefix).
MAX_REPLY_BYTES = 0xFFFFFFFF


def parse_address(address: Address) -> Tuple[str, int]:
    """``"host:port"``, ``"[v6]:port"`` or ``(host, port)``."""
    if isinstance(address, tuple):
        host, port = address
        return str(host), int(port)
    text = str(address)
    if text.startswith("["):
        host, sep, port = text[1:].partition("]:")
        if not sep:
            raise ValueError(f"address {text!r}: expected [v6-address]:port")
    else:
        host, sep, port = text.rpartition(":")
        if not sep:
            raise ValueError(f"address {text!r}: expected host:port")
    try:
        return host, int(port)
    except ValueError:
        raise ValueError(f"address {text!r}: port {port!r} is not a number") from None


class ReplyBuffers:
    """Large reply buffers, reused once no array refers to them any more.

    Results are numpy views of the reply's bytes; a fresh 20 MiB buffer for a million hits
    costs more in page faults than the copy from the socket, so buffers of at least
    ``min_bytes`` go back to a small free list when the last view of them dies (numpy keeps
    one root memoryview per buffer alive for as long as any view exists; the finalizer
    watches it). At most ``keep`` buffers are kept.
    """

    def __init__(self, keep: int = 2, min_bytes: int = 1 << 20) -> None:
        self._keep = keep
        self._min = min_bytes
        self._lock = threading.Lock()
        self._free: List[bytearray] = []

    def take(self, n: int) -> bytearray:
        if n >= self._min:
            with self._lock:
                fits = [b for b in self._free if n <= len(b) <= 2 * n]
                if fits:
                    raw = min(fits, key=len)
                    self._free.remove(raw)
                    return raw
        return bytearray(n)

    def wrap(self, raw: bytearray, n: int) -> np.ndarray:
        """The first `n` bytes of `raw` as the array every view of this reply derives from."""
        store = np.frombuffer(raw, dtype=np.uint8, count=n)
        if len(raw) >= self._min:
            weakref.finalize(store.base, self._give_back, raw)
        return store

    def _give_back(self, raw: bytearray) -> None:
        with self._lock:
            if len(self._free) < self._keep:
                self._free.append(raw)

    def clear(self) -> None:
        with self._lock:
            self._free.clear()


class Connection:
    """One TCP connection to pathkd-server with a reader thread. Thread-safe."""

    def __init__(self, address: Address, connect_timeout: Optional[float]) -> None:
        host, port = parse_address(address)
        self.address = (host, port)
        self._sock = socket.create_connection((host, port), timeout=connect_timeout)
        self._sock.settimeout(None)
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._send_lock = threading.Lock()
        self._state_lock = threading.Lock()
        self._pending: Deque[Tuple[int, Future, Decoder]] = collections.deque()
        self._next_id = 1
        self._closed: Optional[BaseException] = None
        self._buffers = ReplyBuffers()
        self._reader = threading.Thread(
            target=self._read_loop, name=f"pathkd-reader-{host}:{port}", daemon=True
        )
        self._reader.start()

    # -- requests ----------------------------------------------------------------------

    def submit(
        self, encode: Callable[[int], Sequence[memoryview]], decode: Decoder
    ) -> "Future[T]":
        """Sends one request and returns the future of its decoded reply.

        ``encode(request_id)`` returns the buffers of one size-prefixed Envelope;
        ``decode(reply)`` turns the reply into the future's value (raising an Error reply's
        exception). The future cannot be cancelled: its reply will come regardless.
        """
        future: Future = Future()
        future.set_running_or_notify_cancel()
        with self._send_lock:
            with self._state_lock:
                if self._closed is not None:
                    raise self._closed_error()
                request_id = self._next_id
                self._next_id += 1
            buffers = encode(request_id)
            with self._state_lock:
                if self._closed is not None:
                    raise self._closed_error()
                self._pending.append((request_id, future, decode))
            try:
                self._send_all(buffers)
            except OSError as e:
                self._fail(_errors.ConnectionClosed(f"sending to the server failed: {e}"))
        return future

    def send_raw(self, data: bytes, decode: Decoder, request_id: int = 0) -> "Future[T]":
        """Writes bytes as they are and expects one reply for them (tests of malformed
        input); `request_id` is the id that reply will carry."""
        future: Future = Future()
        future.set_running_or_notify_cancel()
        with self._send_lock:
            with self._state_lock:
                if self._closed is not None:
                    raise self._closed_error()
                self._pending.append((request_id, future, decode))
            try:
                self._send_all([memoryview(data)])
            except OSError as e:
                self._fail(_errors.ConnectionClosed(f"sending to the server failed: {e}"))
        return future

    def _send_all(self, buffers: Sequence[memoryview]) -> None:
        views: List[memoryview] = [b.cast("B") if b.format != "B" else b for b in buffers]
        views = [v for v in views if v.nbytes]
        while views:
            sent = self._sock.sendmsg(views[:64])
            while sent:
                if sent >= views[0].nbytes:
                    sent -= views[0].nbytes
                    views.pop(0)
                else:
                    views[0] = views[0][sent:]
                    sent = 0

    @property
    def outstanding(self) -> int:
        """Requests sent whose replies have not arrived."""
        with self._state_lock:
            return len(self._pending)

    @property
    def closed(self) -> bool:
        with self._state_lock:
            return self._closed is not None

    # -- replies -----------------------------------------------------------------------

    def _recv_exactly(self, view: memoryview) -> bool:
        """Fills `view`; False on a clean end of stream before the first byte."""
        got = 0
        while got < len(view):
            n = self._sock.recv_into(view[got:])
            if n == 0:
                if got == 0:
                    return False
                raise _errors.ConnectionClosed(
                    f"the server closed the connection in the middle of a reply "
                    f"({got} of {len(view)} bytes)"
                )
            got += n
        return True

    def _read_loop(self) -> None:
        try:
            prefix = bytearray(4)
            while True:
                if not self._recv_exactly(memoryview(prefix)):
                    self._fail(_errors.ConnectionClosed("the server closed the connection"))
                    return
                (length,) = struct.unpack("<I", prefix)
                if length < 8:
                    raise _errors.ProtocolError(f"reply length prefix {length} is below 8")
                raw = self._buffers.take(4 + length)
                raw[:4] = prefix
                if not self._recv_exactly(memoryview(raw)[4 : 4 + length]):
                    raise _errors.ConnectionClosed("the server closed the connection")
                self._dispatch(Reply(self._buffers.wrap(raw, 4 + length)))
                del raw
        except (_errors.ProtocolError, _errors.ConnectionClosed, _errors.Error) as e:
            self._fail(e)
        except OSError as e:
            self._fail(_errors.ConnectionClosed(f"reading from the server failed: {e}"))
        except BaseException as e:  # never leave futures hanging
            self._fail(_errors.ProtocolError(f"reader failed: {e!r}"))

    def _dispatch(self, reply: Reply) -> None:
        with self._state_lock:
            head = self._pending[0] if self._pending else None
            # An Error with request id 0 answers the oldest request: the server sends it
            # when it could not read the request's id (MalformedMessage, BadFrame) or
            # before any request (LimitExceeded for the connection limit).
            matches = head is not None and (
                reply.request_id == head[0]
                or (reply.request_id == 0 and reply.error() is not None)
            )
            if matches:
                self._pending.popleft()
        if head is None:
            err = reply.error()
            raise err if err is not None else _errors.ProtocolError(
                f"unsolicited {reply.type_name} reply (request id {reply.request_id})"
            )
        if not matches:
            raise _errors.ProtocolError(
                f"reply with request id {reply.request_id} ({reply.type_name}) while "
                f"request {head[0]} is the oldest unanswered: replies out of order"
            )
        _, future, decode = head
        try:
            value = decode(reply)
        except BaseException as e:
            future.set_exception(e)
        else:
            future.set_result(value)

    def _closed_error(self) -> BaseException:
        closed = self._closed
        if isinstance(closed, _errors.Error):  # an unsolicited Error before closing
            return _errors.error_for(closed.code, closed.message, closed.element)
        if isinstance(closed, _errors.ConnectionClosed):
            return _errors.ConnectionClosed(str(closed))
        return _errors.ConnectionClosed(f"the connection is closed: {closed}")

    def _fail(self, error: BaseException) -> None:
        """Closes the connection; every unanswered request fails with `error`."""
        with self._state_lock:
            if self._closed is None:
                self._closed = error
            pending = list(self._pending)
            self._pending.clear()
        try:
            self._sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        for _, future, _ in pending:
            if not future.done():
                future.set_exception(error)

    def close(self) -> None:
        """Closes the socket; unanswered requests fail with ConnectionClosed."""
        self._fail(_errors.ConnectionClosed("the client closed the connection"))
        if threading.current_thread() is not self._reader:
            self._reader.join(timeout=10)
        try:
            self._sock.close()
        except OSError:
            pass
        self._buffers.clear()
