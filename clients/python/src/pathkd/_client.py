"""The client API: connect(), Client, Scene."""

from __future__ import annotations

import operator
import threading
from concurrent.futures import Future
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from . import _codec, _errors
from ._codec import Reply
from ._connection import Address, Connection
from ._types import MOTIONS, CastResult, FrameBuilt, Mesh, ServerStats, TraceReply, Welcome
from .wire.TraceMode import TraceMode

__all__ = ["connect", "Client", "Scene"]

_U32_MAX = 0xFFFFFFFF
_U64_MAX = 0xFFFFFFFFFFFFFFFF
DEFAULT_TIMEOUT = 60.0


# --- argument conversion ---------------------------------------------------------------


def _flat(array: Any, dtype: str, what: str, columns: int) -> np.ndarray:
    a = np.asarray(array)
    if a.ndim == 2 and a.shape[1] != columns:
        raise ValueError(f"{what}: expected shape (n, {columns}), got {a.shape}")
    if a.ndim not in (1, 2):
        raise ValueError(f"{what}: expected shape (n, {columns}) (or flat), got {a.shape}")
    if dtype == "<u4":
        if a.size and a.dtype.kind not in "iu":
            raise TypeError(f"{what}: expected integer indices, got dtype {a.dtype}")
        if a.size and a.dtype.kind == "i" and a.min() < 0:
            raise ValueError(f"{what}: negative index {int(a.min())}")
        if a.size and a.max() > _U32_MAX:
            raise ValueError(f"{what}: index {int(a.max())} does not fit uint32")
    elif a.size and a.dtype.kind not in "biuf":
        raise TypeError(f"{what}: expected numbers, got dtype {a.dtype}")
    return np.ascontiguousarray(a, dtype=dtype).reshape(-1)


def _transform12(transform: Any, what: str) -> np.ndarray:
    t = np.asarray(transform, dtype=np.float64)
    if t.shape == (4, 4):
        if not np.array_equal(t[3], [0.0, 0.0, 0.0, 1.0]):
            raise ValueError(f"{what}: a 4x4 transform must end with the row 0 0 0 1")
        t = t[:3]
    if t.shape not in ((3, 4), (12,)):
        raise ValueError(f"{what}: expected a (3, 4) or (4, 4) matrix, got shape {t.shape}")
    return np.ascontiguousarray(t, dtype="<f4").reshape(-1)


_MOTION_CODES = {name: code for code, name in enumerate(MOTIONS)}  # the schema's numbers
_I32_MAX = 0x7FFFFFFF


def _is_instance(instance_of: Any) -> bool:
    """Whether a mesh's instance_of names a mesh (None and -1 do not)."""
    return instance_of is not None and operator.index(instance_of) != -1


def _mesh_fields(mesh: Any) -> Tuple[Any, Any, Any, Any, Any]:
    """(vertices, triangles, transform, motion, instance_of) of any accepted mesh form."""
    if isinstance(mesh, Mesh):
        return mesh.vertices, mesh.triangles, mesh.transform, mesh.motion, mesh.instance_of
    if isinstance(mesh, Mapping):
        tris = next((mesh[k] for k in ("triangles", "faces", "indices") if k in mesh), None)
        instance_of = mesh.get("instance_of")
        # An instance has no geometry of its own (any it is given goes to the server,
        # which refuses it).
        if not _is_instance(instance_of) and ("vertices" not in mesh or tris is None):
            raise ValueError("a mesh dict needs 'vertices' and 'triangles' (or 'instance_of')")
        return (
            mesh.get("vertices"),
            tris,
            mesh.get("transform"),
            mesh.get("motion", "deforming"),
            instance_of,
        )
    if isinstance(mesh, (tuple, list)):
        if len(mesh) not in (2, 3):
            raise ValueError("a mesh tuple is (vertices, triangles[, transform])")
        return mesh[0], mesh[1], mesh[2] if len(mesh) == 3 else None, "deforming", None
    if hasattr(mesh, "vertices") and (hasattr(mesh, "triangles") or hasattr(mesh, "faces")):
        tris = mesh.triangles if hasattr(mesh, "triangles") else mesh.faces  # trimesh: faces
        return mesh.vertices, tris, getattr(mesh, "transform", None), "deforming", None
    raise TypeError(f"not a mesh: {type(mesh).__name__}")


def _mesh_arrays(mesh: Any, index: int) -> _codec.MeshArrays:
    vertices, triangles, transform, motion, instance_of = _mesh_fields(mesh)
    if vertices is None and triangles is None and not _is_instance(instance_of):
        raise ValueError(f"mesh {index}: no vertices and triangles, and not an instance")
    positions = _flat(
        () if vertices is None else vertices, "<f4", f"mesh {index} vertices", 3
    )
    indices = _flat(
        np.zeros(0, np.uint32) if triangles is None else triangles,
        "<u4",
        f"mesh {index} triangles",
        3,
    )
    t = None if transform is None else _transform12(transform, f"mesh {index} transform")
    code = _MOTION_CODES.get(motion) if isinstance(motion, str) else None
    if code is None:
        raise ValueError(
            f"mesh {index}: motion must be one of {', '.join(map(repr, MOTIONS))}, "
            f"not {motion!r}"
        )
    if _is_instance(instance_of):
        of = operator.index(instance_of)
        if not 0 <= of <= _I32_MAX:
            raise ValueError(f"mesh {index}: instance_of {of} is not a mesh index (or -1)")
    else:
        of = -1
    return positions, indices, t, code, of


def _uint(value: Any, limit: int, what: str) -> int:
    v = operator.index(value)
    if not 0 <= v <= limit:
        raise ValueError(f"{what} {v} is out of range")
    return v


_HALF_RAY = np.dtype([("xyz", "V12"), ("t", "<f4")])  # ox oy oz tmin, or dx dy dz tmax
_scratch = threading.local()
_SCRATCH_MAX_BYTES = 64 << 20


def _scratch_rays(count: int) -> np.ndarray:
    """A (count, 8) float32 array of this thread's, reused from call to call: the rays are
    sent before the call that converted them returns, and fresh pages cost more than the
    conversion itself."""
    buf = getattr(_scratch, "rays", None)
    if buf is None or buf.shape[0] < count:
        buf = np.empty((count, 8), dtype="<f4")
        if buf.nbytes <= _SCRATCH_MAX_BYTES:
            _scratch.rays = buf
    return buf[:count]


def _rays8(rays: Any, tnear: Optional[float], tfar: Optional[float]) -> Tuple[np.ndarray, tuple]:
    """Rays as one flat float32 array of 8 per ray, without a copy when they already are.
    Six-column rays are converted into a scratch array valid until the next conversion on
    the same thread."""
    a = np.asarray(rays)
    if a.ndim < 1 or a.shape[-1] not in (6, 8):
        raise ValueError(
            f"rays: expected shape (..., 6) [ox oy oz dx dy dz] or (..., 8) "
            f"[ox oy oz tmin dx dy dz tmax], got {a.shape}"
        )
    shape = a.shape[:-1]
    if a.shape[-1] == 8:
        if tnear is not None or tfar is not None:
            raise ValueError("tnear/tfar apply to 6-column rays; 8-column rays carry tmin, tmax")
        return np.ascontiguousarray(a, dtype="<f4").reshape(-1), shape
    six = a.reshape(-1, 6)
    out = _scratch_rays(six.shape[0])
    bounds = (0.0 if tnear is None else tnear, np.inf if tfar is None else tfar)
    if six.dtype == np.dtype("<f4") and six.flags.c_contiguous:
        # Origin and direction as 12-byte items into [origin, tmin], [direction, tmax]:
        # one memcpy per item, faster than numpy's float-by-float strided copy.
        halves = out.view(_HALF_RAY).reshape(-1, 2)
        halves["xyz"] = six.view("V12").reshape(-1, 2)
        halves["t"] = bounds
    else:  # other dtypes or strides: converted while copied
        halves = out.reshape(-1, 2, 4)
        halves[:, :, 0:3] = six.reshape(-1, 2, 3)
        halves[:, :, 3] = bounds
    return out.reshape(-1), shape


def _cast_result(reply: TraceReply) -> CastResult:
    hits = reply.hits
    assert hits is not None
    shape = reply.shape
    uvs = np.lib.stride_tricks.as_strided(
        hits["u"], shape=(hits.shape[0], 2), strides=(hits.strides[0], 4)
    )
    return CastResult(
        {
            "t_hit": hits["t"].reshape(shape),
            "geometry_ids": hits["mesh"].reshape(shape),
            "primitive_ids": hits["prim"].reshape(shape),
            "primitive_uvs": uvs.reshape(shape + (2,)),
        },
        frame=reply.frame,
        scene_id=reply.scene_id,
    )


# --- the client ------------------------------------------------------------------------


class Client:
    """A connection to pathkd-server. Use :func:`connect`, which also says Hello.

    Thread-safe: requests from several threads are sent whole, one after another, and
    every reply goes to the request it answers. Scenes belong to their connection; the
    server drops them when it closes. Use it as a context manager, or call :meth:`close`.

    Args:
        address: ``"host:port"``, ``"[v6]:port"`` or ``(host, port)``.
        timeout: seconds to connect, and to wait for each reply in the blocking calls
            (``None``: no limit). The ``*_async`` calls return futures and never time out.
    """

    def __init__(self, address: Address, *, timeout: Optional[float] = DEFAULT_TIMEOUT) -> None:
        self.timeout = timeout
        self._conn = Connection(address, timeout)
        self.welcome: Optional[Welcome] = None
        self._max_message_bytes = _U32_MAX

    # -- plumbing --------------------------------------------------------------------

    def submit(self, encode, decode) -> Future:
        """Low level: sends one request, ``encode(request_id)`` -> buffers of a size-prefixed
        Envelope, and returns the future of ``decode(reply)`` (see ``pathkd._codec``).
        A request longer than the server's ``max_message_bytes`` is refused here with
        :class:`LimitExceeded` (the server would close the connection with BadFrame)."""

        def checked(request_id: int):
            buffers = encode(request_id)
            body = sum(b.nbytes for b in buffers) - 4
            if body > self._max_message_bytes:
                raise _errors.LimitExceeded(
                    f"a request of {body} bytes exceeds the server's max_message_bytes of "
                    f"{self._max_message_bytes} (refused by the client; the server would close "
                    f"the connection)",
                    element=body,
                )
            return buffers

        return self._conn.submit(checked, decode)

    def send_raw(self, data: bytes, request_id: int = 0) -> "Future[Reply]":
        """Low level, for tests: writes `data` as it is and returns the future of the one
        reply expected for it (a :class:`pathkd._codec.Reply`; an Error reply raises)."""

        def decode(reply: Reply) -> Reply:
            err = reply.error()
            if err is not None:
                raise err
            return reply

        return self._conn.send_raw(data, decode, request_id)

    def _wait(self, future: Future):
        return future.result(self.timeout)

    @property
    def outstanding(self) -> int:
        """Requests sent whose replies have not arrived yet."""
        return self._conn.outstanding

    @property
    def closed(self) -> bool:
        return self._conn.closed

    @property
    def address(self) -> Tuple[str, int]:
        return self._conn.address

    # -- requests ----------------------------------------------------------------------

    def hello(
        self,
        client_name: str = "pathkd-python",
        auth_token: Optional[str] = None,
        protocol_version: int = _codec.PROTOCOL_VERSION,
    ) -> Welcome:
        """Says Hello (the first request of every connection) and returns the Welcome.

        Raises Unauthorized or ProtocolMismatch (the server then closes the connection).
        """
        welcome = self._wait(
            self._conn.submit(
                lambda rid: _codec.encode_hello(rid, client_name, auth_token, protocol_version),
                _codec.decode_welcome,
            )
        )
        self.welcome = welcome
        self._max_message_bytes = welcome.limits.max_message_bytes
        return welcome

    def create_scene_async(
        self, meshes: Iterable[Any], frame: int = 0, structure: str = "kd", refit: bool = False
    ) -> "Future[Scene]":
        """Sends CreateScene and returns the future :class:`Scene` (done once its first
        frame is built).

        Args:
            meshes: each a :class:`Mesh`, a ``(vertices, triangles[, transform])`` tuple, a
                dict with those keys (and optionally ``motion`` and ``instance_of``), or an
                object with ``vertices`` and ``triangles`` (or ``faces``, as trimesh has)
                attributes. vertices: ``(N, 3)`` floats; triangles: ``(M, 3)`` integer
                indices into this mesh's vertices; transform: ``(3, 4)`` (or ``(4, 4)``)
                affine matrix; motion: ``"deforming"`` (default), ``"rigid"`` (only the
                transform may change) or ``"static"`` (nothing may); instance_of: the index
                of an earlier mesh whose geometry this one reuses (then no vertices or
                triangles of its own). A mesh's position in the list is its geometry id in
                the hits.
            frame: the number of the first frame.
            structure: ``"kd"`` (the paper's kd-tree, the default) or ``"bvh"`` (a BVH from
                the same construction, faster to build and to trace).
            refit: BVH only: refit the previous frame's boxes instead of rebuilding (for
                meshes that deform without changing topology).
        """
        if structure not in ("kd", "bvh"):
            raise ValueError(f"structure must be 'kd' or 'bvh', not {structure!r}")
        if refit and structure != "bvh":
            raise ValueError("refit applies to structure='bvh' only")
        code = 1 if structure == "bvh" else 0
        arrays = [_mesh_arrays(m, i) for i, m in enumerate(meshes)]
        first = _uint(frame, _U64_MAX, "frame")
        vertex_counts = [int(m[0].size // 3) for m in arrays]
        motions = [MOTIONS[m[3]] for m in arrays]
        instance_of = [m[4] for m in arrays]

        def decode(reply: Reply) -> Scene:
            return Scene(
                self, _codec.decode_scene_created(reply), vertex_counts, motions, instance_of
            )

        return self.submit(
            lambda rid: _codec.encode_create_scene(rid, arrays, first, code, refit), decode
        )

    def create_scene(
        self, meshes: Iterable[Any], frame: int = 0, structure: str = "kd", refit: bool = False
    ) -> "Scene":
        """Creates a scene owned by this connection and builds its first frame; see
        :meth:`create_scene_async`. Like Open3D's ``RaycastingScene`` with
        ``add_triangles`` called for each mesh."""
        return self._wait(self.create_scene_async(meshes, frame, structure, refit))

    def stats_async(self) -> "Future[ServerStats]":
        return self.submit(_codec.encode_stats, _codec.decode_stats)

    def stats(self) -> ServerStats:
        """The server's counters since it started (all connections)."""
        return self._wait(self.stats_async())

    def close(self) -> None:
        """Closes the connection; the server drops its scenes. Requests still unanswered
        fail with :class:`ConnectionClosed`."""
        self._conn.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        conn = getattr(self, "_conn", None)
        if conn is not None and not conn.closed:
            conn.close()

    def __repr__(self) -> str:
        host, port = self.address
        state = "closed" if self.closed else "open"
        return f"<pathkd.Client {host}:{port} {state}>"


def connect(
    address: Address,
    auth_token: Optional[str] = None,
    timeout: Optional[float] = DEFAULT_TIMEOUT,
    client_name: str = "pathkd-python",
) -> Client:
    """Connects to pathkd-server and says Hello.

    Args:
        address: ``"host:port"``, ``"[v6]:port"`` or ``(host, port)``.
        auth_token: the server's ``--auth-token-file`` contents, when it has one.
        timeout: seconds to connect and to wait for each blocking call's reply (None: no
            limit); a reply that takes longer raises ``TimeoutError`` (the connection stays
            usable: the reply is matched when it comes).
        client_name: for the server's log.

    Raises:
        Unauthorized, ProtocolMismatch, LimitExceeded (too many connections): the server
        closes the connection; ``OSError`` when it cannot be reached.
    """
    client = Client(address, timeout=timeout)
    try:
        client.hello(client_name, auth_token)
    except BaseException:
        client.close()
        raise
    return client


# --- scenes ------------------------------------------------------------------------------


class Scene:
    """A scene on the server: its meshes, their latest positions and transforms, and the
    kd-tree of its latest built frame. Made by :meth:`Client.create_scene`.

    Frames: each :meth:`update` sends a frame, numbered one past the highest this object
    sent unless ``frame`` is given. Queries trace, by default, the newest frame this object
    asked for (waiting on the server for a pipelined update to be built) or a later one,
    so results always reflect every update sent before them, as with Open3D's scene;
    ``min_frame=0`` traces whatever frame is built. A refused update is forgotten: later
    queries wait for the frames before it.
    """

    def __init__(
        self,
        client: Client,
        created: FrameBuilt,
        vertex_counts: List[int],
        motions: Optional[List[str]] = None,
        instance_of: Optional[List[int]] = None,
    ) -> None:
        self.client = client
        self.id: int = created.scene_id
        self.vertex_counts: Tuple[int, ...] = tuple(vertex_counts)
        #: Each mesh's motion (``"deforming"``, ``"rigid"`` or ``"static"``), as created.
        self.motions: Tuple[str, ...] = tuple(motions or ["deforming"] * len(vertex_counts))
        #: Each mesh's ``instance_of`` (-1: not an instance), as created.
        self.instance_of: Tuple[int, ...] = tuple(instance_of or [-1] * len(vertex_counts))
        #: The newest FrameBuilt (or the creation) this object has seen.
        self.last_built: FrameBuilt = created
        self._lock = threading.Lock()  # frame bookkeeping only; never held during I/O
        self._requested = created.frame
        self._built = created.frame
        self._next_frame = created.frame + 1
        self._pending_frames: set = set()
        self._dropped = False

    @property
    def num_geometries(self) -> int:
        """Meshes in the scene (geometry ids are 0 .. num_geometries - 1)."""
        return len(self.vertex_counts)

    @property
    def frame(self) -> int:
        """The newest frame asked for and not refused (what queries trace by default)."""
        with self._lock:
            return self._requested

    # -- frames ------------------------------------------------------------------------

    def update_async(
        self,
        positions: Optional[Mapping[int, Any]] = None,
        transforms: Optional[Mapping[int, Any]] = None,
        frame: Optional[int] = None,
    ) -> "Future[FrameBuilt]":
        """Sends UpdateFrame without waiting: deforms and/or moves meshes, and the server
        rebuilds the tree. Queries sent after it trace the new frame.

        Args:
            positions: ``{geometry id: (N, 3) array}``, the mesh's full new vertex positions
                (deforming meshes that are not instances only).
            transforms: ``{geometry id: (3, 4) or (4, 4) array}``, the mesh's new transform
                (any mesh but a static one).
            frame: the frame's number (it must exceed every number the scene accepted);
                default one past the highest this object sent.
        """
        pos = [
            (_uint(k, _U32_MAX, "mesh"), _flat(v, "<f4", f"positions of mesh {k}", 3))
            for k, v in (positions or {}).items()
        ]
        trs = [
            (_uint(k, _U32_MAX, "mesh"), _transform12(v, f"transform of mesh {k}"))
            for k, v in (transforms or {}).items()
        ]
        explicit = None if frame is None else _uint(frame, _U64_MAX, "frame")
        number = [0]

        def encode(rid: int):
            # Runs under the connection's send lock: frame numbers follow the wire order.
            with self._lock:
                n = self._next_frame if explicit is None else explicit
                self._next_frame = max(self._next_frame, n + 1)
            buffers = _codec.encode_update_frame(rid, self.id, n, pos, trs)
            with self._lock:
                number[0] = n
                self._pending_frames.add(n)
                self._requested = max(self._requested, n)
            return buffers

        future = self.client.submit(encode, _codec.decode_frame_built)
        future.add_done_callback(lambda f: self._frame_done(number[0], f))
        return future

    def _frame_done(self, frame: int, future: Future) -> None:
        # Runs on the reader thread (or here, if the reply came first): no I/O, no waiting.
        with self._lock:
            self._pending_frames.discard(frame)
            if future.exception() is None:
                built = future.result()
                if built.frame >= self._built:
                    self._built = built.frame
                    self.last_built = built
            elif frame == self._requested:
                self._requested = max(self._pending_frames | {self._built})

    def update(
        self,
        positions: Optional[Mapping[int, Any]] = None,
        transforms: Optional[Mapping[int, Any]] = None,
        frame: Optional[int] = None,
    ) -> FrameBuilt:
        """Sends a frame and waits until it is built; see :meth:`update_async`."""
        return self.client._wait(self.update_async(positions, transforms, frame))

    # -- queries -----------------------------------------------------------------------

    def trace_async(
        self,
        rays: Any,
        mode: str = "closest",
        min_frame: Optional[int] = None,
        tnear: Optional[float] = None,
        tfar: Optional[float] = None,
    ) -> "Future[TraceReply]":
        """Low level: sends TraceRays and returns the future of the raw :class:`TraceReply`.
        See :meth:`cast_rays` for the arguments."""
        wire_mode = {"closest": TraceMode.Closest, "any": TraceMode.Any}.get(mode)
        if wire_mode is None:
            raise ValueError(f"mode must be 'closest' or 'any', not {mode!r}")
        return self._trace(rays, wire_mode, min_frame, tnear, tfar, lambda r: r)

    def _trace(self, rays, wire_mode, min_frame, tnear, tfar, shape_result) -> Future:
        floats, shape = _rays8(rays, tnear, tfar)
        count = floats.size // 8
        asked = None if min_frame is None else _uint(min_frame, _U64_MAX, "min_frame")

        def encode(rid: int):
            if asked is None:
                with self._lock:
                    wanted = self._requested
            else:
                wanted = asked
            return _codec.encode_trace_rays(rid, self.id, floats, wire_mode, wanted)

        def decode(reply: Reply):
            return shape_result(_codec.decode_hits(reply, self.id, wire_mode, count, shape))

        return self.client.submit(encode, decode)

    def cast_rays_async(
        self, rays: Any, min_frame: Optional[int] = None
    ) -> "Future[CastResult]":
        """Sends a closest-hit query without waiting; the rays are on their way (and may be
        reused) when it returns. The future's value is what :meth:`cast_rays` returns."""
        return self._trace(rays, TraceMode.Closest, min_frame, None, None, _cast_result)

    def cast_rays(self, rays: Any, min_frame: Optional[int] = None) -> CastResult:
        """Closest hit of every ray, like Open3D's ``RaycastingScene.cast_rays``.

        Args:
            rays: ``(..., 6)`` ``[ox oy oz dx dy dz]`` (Open3D's layout; hits for
                ``0 <= t < inf``), or ``(..., 8)`` ``[ox oy oz tmin dx dy dz tmax]`` (pathkd's,
                sent without a copy when float32 and contiguous). ``t`` is in units of the
                direction's length.
            min_frame: trace this frame or a later one (default: :attr:`frame`; 0: the latest
                built).

        Returns:
            A :class:`CastResult` dict shaped like the rays' leading dimensions: ``t_hit``
            float32 (``inf`` on a miss), ``geometry_ids`` and ``primitive_ids`` uint32
            (:data:`INVALID_ID` on a miss), ``primitive_uvs`` float32 ``(..., 2)``
            (barycentric weights of the triangle's 2nd and 3rd vertex); zero-copy views of
            the reply. ``result.frame`` is the frame traced.
        """
        return self.client._wait(self.cast_rays_async(rays, min_frame))

    def test_occlusions_async(
        self,
        rays: Any,
        tnear: Optional[float] = None,
        tfar: Optional[float] = None,
        min_frame: Optional[int] = None,
    ) -> "Future[np.ndarray]":
        """Sends an any-hit query without waiting; see :meth:`test_occlusions`."""
        return self._trace(
            rays, TraceMode.Any, min_frame, tnear, tfar, lambda r: r.occluded.reshape(r.shape)
        )

    def test_occlusions(
        self,
        rays: Any,
        tnear: Optional[float] = None,
        tfar: Optional[float] = None,
        min_frame: Optional[int] = None,
    ) -> np.ndarray:
        """Whether each ray hits anything, like Open3D's ``test_occlusions``: a bool array
        shaped like the rays' leading dimensions. ``tnear``/``tfar`` (default 0 and inf)
        bound 6-column rays; 8-column rays carry their own."""
        return self.client._wait(self.test_occlusions_async(rays, tnear, tfar, min_frame))

    # -- lifetime ----------------------------------------------------------------------

    def drop_async(self) -> "Future[int]":
        future = self.client.submit(
            lambda rid: _codec.encode_drop_scene(rid, self.id), _codec.decode_scene_dropped
        )
        self._dropped = True
        return future

    def drop(self) -> None:
        """Drops the scene on the server (queries already sent still answer)."""
        self.client._wait(self.drop_async())

    def __enter__(self) -> "Scene":
        return self

    def __exit__(self, *exc) -> None:
        if not self._dropped and not self.client.closed:
            self.drop()

    def __repr__(self) -> str:
        return f"<pathkd.Scene {self.id}: {self.num_geometries} meshes, frame {self.frame}>"
