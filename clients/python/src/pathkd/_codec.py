"""Requests to bytes and reply bytes to values, with the flatc-generated pathkd.wire code.

Every encoder returns the list of buffers that together form one size-prefixed
``Envelope`` buffer (file identifier ``PKD1``), ready for ``socket.sendmsg``. Large
arrays are written into the builder once (no intermediate ``bytes``), and a trace's rays
are not copied at all: the buffer is laid out so that the rays vector is its last field,
and the caller's array is sent after the header as it is.
"""

from __future__ import annotations

import struct
from typing import List, Optional, Sequence, Tuple

import flatbuffers
import numpy as np

from . import _errors
from ._types import (
    HIT_DTYPE,
    FrameBuilt,
    Limits,
    ServerStats,
    TraceReply,
    TreeStats,
    Welcome,
)
from .wire import CreateScene as _CreateScene
from .wire import DropScene as _DropScene
from .wire import Envelope as _Envelope
from .wire import Error as _Error
from .wire import FrameBuilt as _FrameBuilt
from .wire import Hello as _Hello
from .wire import Hits as _Hits
from .wire import Mesh as _Mesh
from .wire import MeshPositions as _MeshPositions
from .wire import MeshTransform as _MeshTransform
from .wire import SceneCreated as _SceneCreated
from .wire import SceneDropped as _SceneDropped
from .wire import Stats as _Stats
from .wire import StatsReply as _StatsReply
from .wire import TraceRays as _TraceRays
from .wire import UpdateFrame as _UpdateFrame
from .wire import Welcome as _Welcome
from .wire.ErrorCode import ErrorCode
from .wire.Message import Message
from .wire.TraceMode import TraceMode

FILE_IDENTIFIER = b"PKD1"
PROTOCOL_VERSION = 1
FLOATS_PER_RAY = 8

_F32 = np.dtype("<f4")
_U32 = np.dtype("<u4")
_MESSAGE_NAMES = {v: k for k, v in vars(Message).items() if not k.startswith("_")}
_CODE_NAMES = {v: k for k, v in vars(ErrorCode).items() if not k.startswith("_")}

Buffers = List[memoryview]


# --- encoding -------------------------------------------------------------------------


def _vector(b: flatbuffers.Builder, values: np.ndarray, dtype: np.dtype) -> int:
    """Writes a 1-D array as a FlatBuffers vector with a single copy."""
    n = int(values.size)
    b.StartVector(dtype.itemsize, n, dtype.alignment)
    b.head = b.head - n * dtype.itemsize
    if n:
        np.frombuffer(b.Bytes, dtype=dtype, count=n, offset=b.head)[...] = values.reshape(-1)
    return b.EndVector()


def _finish(b: flatbuffers.Builder, request_id: int, message_type: int, message: int) -> int:
    _Envelope.EnvelopeStart(b)
    _Envelope.EnvelopeAddRequestId(b, request_id)
    _Envelope.EnvelopeAddMessageType(b, message_type)
    _Envelope.EnvelopeAddMessage(b, message)
    envelope = _Envelope.EnvelopeEnd(b)
    b.FinishSizePrefixed(envelope, FILE_IDENTIFIER)
    return b.Head()


def _output(b: flatbuffers.Builder, request_id: int, message_type: int, message: int) -> Buffers:
    head = _finish(b, request_id, message_type, message)
    return [memoryview(b.Bytes)[head:]]


def encode_hello(
    request_id: int,
    client_name: str,
    auth_token: Optional[str],
    protocol_version: int = PROTOCOL_VERSION,
) -> Buffers:
    b = flatbuffers.Builder(256 + 4 * (len(client_name) + len(auth_token or "")))
    name = b.CreateString(client_name)
    token = b.CreateString(auth_token) if auth_token is not None else None
    _Hello.HelloStart(b)
    _Hello.HelloAddProtocolVersion(b, protocol_version)
    _Hello.HelloAddClientName(b, name)
    if token is not None:
        _Hello.HelloAddAuthToken(b, token)
    return _output(b, request_id, Message.Hello, _Hello.HelloEnd(b))


# positions, indices, transform (12 floats or None), motion (the schema's Motion number),
# instance_of (-1: not an instance)
MeshArrays = Tuple[np.ndarray, np.ndarray, Optional[np.ndarray], int, int]


def encode_create_scene(
    request_id: int, meshes: Sequence[MeshArrays], frame: int, structure: int = 0, refit: bool = False
) -> Buffers:
    """meshes: (float32 positions, uint32 indices, 12 float32 or None, motion, instance_of),
    any length; structure: 0 kd-tree, 1 BVH (the schema's Structure). motion 0 and
    instance_of -1 (the schema's defaults) are not written, as FlatBuffers leaves defaults."""
    size = 512 + sum(m[0].nbytes + m[1].nbytes + 128 for m in meshes)
    b = flatbuffers.Builder(size)
    offsets = []
    for positions, indices, transform, motion, instance_of in meshes:
        iv = _vector(b, indices, _U32)
        pv = _vector(b, positions, _F32)
        tv = _vector(b, transform, _F32) if transform is not None else None
        _Mesh.MeshStart(b)
        _Mesh.MeshAddIndices(b, iv)
        _Mesh.MeshAddPositions(b, pv)
        if tv is not None:
            _Mesh.MeshAddTransform(b, tv)
        _Mesh.MeshAddMotion(b, motion)
        _Mesh.MeshAddInstanceOf(b, instance_of)
        offsets.append(_Mesh.MeshEnd(b))
    _CreateScene.CreateSceneStartMeshesVector(b, len(offsets))
    for off in reversed(offsets):
        b.PrependUOffsetTRelative(off)
    mesh_vector = b.EndVector()
    _CreateScene.CreateSceneStart(b)
    _CreateScene.CreateSceneAddMeshes(b, mesh_vector)
    _CreateScene.CreateSceneAddFrame(b, frame)
    _CreateScene.CreateSceneAddStructure(b, structure)
    _CreateScene.CreateSceneAddRefit(b, refit)
    return _output(b, request_id, Message.CreateScene, _CreateScene.CreateSceneEnd(b))


def encode_update_frame(
    request_id: int,
    scene_id: int,
    frame: int,
    positions: Sequence[Tuple[int, np.ndarray]],
    transforms: Sequence[Tuple[int, np.ndarray]],
) -> Buffers:
    size = 512 + sum(p.nbytes + 64 for _, p in positions) + 128 * len(transforms)
    b = flatbuffers.Builder(size)
    pos_offsets = []
    for mesh, values in positions:
        v = _vector(b, values, _F32)
        _MeshPositions.MeshPositionsStart(b)
        _MeshPositions.MeshPositionsAddMesh(b, mesh)
        _MeshPositions.MeshPositionsAddPositions(b, v)
        pos_offsets.append(_MeshPositions.MeshPositionsEnd(b))
    tr_offsets = []
    for mesh, values in transforms:
        v = _vector(b, values, _F32)
        _MeshTransform.MeshTransformStart(b)
        _MeshTransform.MeshTransformAddMesh(b, mesh)
        _MeshTransform.MeshTransformAddTransform(b, v)
        tr_offsets.append(_MeshTransform.MeshTransformEnd(b))
    pos_vector = tr_vector = None
    if pos_offsets:
        _UpdateFrame.UpdateFrameStartPositionsVector(b, len(pos_offsets))
        for off in reversed(pos_offsets):
            b.PrependUOffsetTRelative(off)
        pos_vector = b.EndVector()
    if tr_offsets:
        _UpdateFrame.UpdateFrameStartTransformsVector(b, len(tr_offsets))
        for off in reversed(tr_offsets):
            b.PrependUOffsetTRelative(off)
        tr_vector = b.EndVector()
    _UpdateFrame.UpdateFrameStart(b)
    _UpdateFrame.UpdateFrameAddSceneId(b, scene_id)
    _UpdateFrame.UpdateFrameAddFrame(b, frame)
    if pos_vector is not None:
        _UpdateFrame.UpdateFrameAddPositions(b, pos_vector)
    if tr_vector is not None:
        _UpdateFrame.UpdateFrameAddTransforms(b, tr_vector)
    return _output(b, request_id, Message.UpdateFrame, _UpdateFrame.UpdateFrameEnd(b))


def encode_trace_rays(
    request_id: int, scene_id: int, floats: np.ndarray, mode: int, min_frame: int
) -> Buffers:
    """floats: a C-contiguous little-endian float32 array (8 per ray), sent without a copy.

    The FlatBuffers builder lays out everything but the rays' data, with the rays vector
    written first so that it ends the buffer; the builder counts positions from the end,
    so leaving out the data (a multiple of 8 bytes, padded if needed) shifts every
    position by the same amount and keeps every offset and alignment. Only the size
    prefix then has to be corrected.
    """
    n = int(floats.size)
    data = n * 4
    pad = (-data) % 8
    b = flatbuffers.Builder(256)
    _TraceRays.TraceRaysStartRaysVector(b, 0)
    b.vectorNumElems = n  # the length the vector will have; its data follows the header
    rays_vector = b.EndVector()
    _TraceRays.TraceRaysStart(b)
    _TraceRays.TraceRaysAddSceneId(b, scene_id)
    _TraceRays.TraceRaysAddRays(b, rays_vector)
    _TraceRays.TraceRaysAddMode(b, mode)
    _TraceRays.TraceRaysAddMinFrame(b, min_frame)
    head = _finish(b, request_id, Message.TraceRays, _TraceRays.TraceRaysEnd(b))
    struct.pack_into("<I", b.Bytes, head, len(b.Bytes) - head - 4 + data + pad)
    out = [memoryview(b.Bytes)[head:]]
    if data:
        out.append(memoryview(floats).cast("B"))
    if pad:
        out.append(memoryview(bytes(pad)))
    return out


def encode_stats(request_id: int) -> Buffers:
    b = flatbuffers.Builder(64)
    _Stats.StatsStart(b)
    return _output(b, request_id, Message.Stats, _Stats.StatsEnd(b))


def encode_drop_scene(request_id: int, scene_id: int) -> Buffers:
    b = flatbuffers.Builder(64)
    _DropScene.DropSceneStart(b)
    _DropScene.DropSceneAddSceneId(b, scene_id)
    return _output(b, request_id, Message.DropScene, _DropScene.DropSceneEnd(b))


# --- decoding -------------------------------------------------------------------------


class Reply:
    """One reply message: the whole size-prefixed buffer, its request id and union type."""

    __slots__ = ("buffer", "request_id", "message_type", "_table")

    def __init__(self, buffer) -> None:  # bytearray, or a uint8 array of the bytes
        if len(buffer) < 12 or bytes(buffer[8:12]) != FILE_IDENTIFIER:
            raise _errors.ProtocolError(
                f"reply of {len(buffer) - 4} bytes is not an Envelope buffer (identifier PKD1)"
            )
        try:
            envelope = _Envelope.Envelope.GetRootAs(buffer, 4)
            self.request_id = envelope.RequestId()
            self.message_type = envelope.MessageType()
            self._table = envelope.Message()
        except Exception as e:  # struct.error, IndexError: offsets outside the buffer
            raise _errors.ProtocolError(f"unreadable reply envelope: {e}") from e
        self.buffer = buffer

    @property
    def type_name(self) -> str:
        return _MESSAGE_NAMES.get(self.message_type, f"type {self.message_type}")

    def as_(self, cls):
        """The union member as the generated class `cls`."""
        if self._table is None:
            raise _errors.ProtocolError(f"reply {self.request_id} carries no message")
        obj = cls()
        obj.Init(self._table.Bytes, self._table.Pos)
        return obj

    def error(self) -> Optional[_errors.Error]:
        """The exception for an Error reply, or None."""
        if self.message_type != Message.Error:
            return None
        e = self.as_(_Error.Error)
        message = e.Message()
        text = message.decode("utf-8", "replace") if message is not None else ""
        return _errors.error_for(e.Code(), text, e.Element(), self.request_id)

    def expect(self, message_type: int):
        """The reply's message as `message_type`; raises its Error, or ProtocolError for
        any other type."""
        err = self.error()
        if err is not None:
            raise err
        if self.message_type != message_type:
            raise _errors.ProtocolError(
                f"reply {self.request_id}: expected {_MESSAGE_NAMES.get(message_type)}, "
                f"got {self.type_name}"
            )
        return self._table


def _tree_stats(s) -> TreeStats:
    if s is None:
        raise _errors.ProtocolError("reply without TreeStats")
    return TreeStats(
        triangles=s.Triangles(),
        nodes=s.Nodes(),
        leaves=s.Leaves(),
        max_depth=s.MaxDepth(),
        references=s.References(),
        oversized=s.Oversized(),
        code_bits=tuple(s.CodeBits(i) for i in range(s.CodeBitsLength())),
        tree_bytes=s.TreeBytes(),
        triangle_bytes=s.TriangleBytes(),
        peak_build_bytes=s.PeakBuildBytes(),
        build_ms=s.BuildMs(),
        structure="bvh" if s.Structure() == 1 else "kd",
        refitted=bool(s.Refitted()),
        rebuilt_triangles=s.RebuiltTriangles(),
        instances=s.Instances(),
    )


def _str(value: Optional[bytes]) -> str:
    return value.decode("utf-8", "replace") if value is not None else ""


def decode_welcome(reply: Reply) -> Welcome:
    reply.expect(Message.Welcome)
    w = reply.as_(_Welcome.Welcome)
    lim = w.Limits()
    if lim is None:
        raise _errors.ProtocolError("Welcome without limits")
    return Welcome(
        protocol_version=w.ProtocolVersion(),
        server_version=_str(w.ServerVersion()),
        device=_str(w.Device()),
        limits=Limits(
            max_message_bytes=lim.MaxMessageBytes(),
            max_rays_per_batch=lim.MaxRaysPerBatch(),
            max_triangles_per_scene=lim.MaxTrianglesPerScene(),
            max_meshes_per_scene=lim.MaxMeshesPerScene(),
            max_scenes_per_connection=lim.MaxScenesPerConnection(),
            max_pipelined_requests=lim.MaxPipelinedRequests(),
            max_memory_bytes=lim.MaxMemoryBytes(),
            max_instances_per_scene=lim.MaxInstancesPerScene(),
        ),
    )


def decode_scene_created(reply: Reply) -> FrameBuilt:
    reply.expect(Message.SceneCreated)
    m = reply.as_(_SceneCreated.SceneCreated)
    stats = _tree_stats(m.Stats())
    return FrameBuilt(m.SceneId(), m.Frame(), stats.build_ms, stats)


def decode_frame_built(reply: Reply) -> FrameBuilt:
    reply.expect(Message.FrameBuilt)
    m = reply.as_(_FrameBuilt.FrameBuilt)
    return FrameBuilt(m.SceneId(), m.Frame(), m.BuildMs(), _tree_stats(m.Stats()), m.WaitMs())


def decode_scene_dropped(reply: Reply) -> int:
    reply.expect(Message.SceneDropped)
    return reply.as_(_SceneDropped.SceneDropped).SceneId()


def decode_stats(reply: Reply) -> ServerStats:
    reply.expect(Message.StatsReply)
    s = reply.as_(_StatsReply.StatsReply)
    errors = {}
    for i in range(s.ErrorsLength()):
        e = s.Errors(i)
        errors[_CODE_NAMES.get(e.Code(), str(e.Code()))] = e.Count()
    return ServerStats(
        uptime_s=s.UptimeS(),
        connections_accepted=s.ConnectionsAccepted(),
        connections_open=s.ConnectionsOpen(),
        scenes_open=s.ScenesOpen(),
        frames_built=s.FramesBuilt(),
        build_ms_p50=s.BuildMsP50(),
        build_ms_p99=s.BuildMsP99(),
        rays_traced=s.RaysTraced(),
        trace_ms_total=s.TraceMsTotal(),
        rays_per_second=s.RaysPerSecond(),
        errors=errors,
        frames_over_budget=s.FramesOverBudget(),
        memory_bytes_in_use=s.MemoryBytesInUse(),
        memory_budget_bytes=s.MemoryBudgetBytes(),
    )


def decode_hits(reply: Reply, scene_id: int, mode: int, rays: int, shape) -> TraceReply:
    """A Hits reply, its arrays zero-copy views of the reply buffer."""
    reply.expect(Message.Hits)
    h = reply.as_(_Hits.Hits)
    tab = h._tab
    if h.SceneId() != scene_id or h.Mode() != mode:
        raise _errors.ProtocolError(
            f"reply {reply.request_id}: Hits for scene {h.SceneId()} mode {h.Mode()}, "
            f"asked scene {scene_id} mode {mode}"
        )
    hits = occluded = None
    try:
        if mode == TraceMode.Closest:
            o = tab.Offset(10)  # Hits.hits
            n = tab.VectorLen(o) if o else 0
            if n != rays:
                raise _errors.ProtocolError(f"Hits: {n} hits for {rays} rays")
            start = tab.Vector(o) if o else 0
            hits = np.frombuffer(reply.buffer, dtype=HIT_DTYPE, count=n, offset=start)
        else:
            o = tab.Offset(12)  # Hits.occluded
            n = tab.VectorLen(o) if o else 0
            if n != rays:
                raise _errors.ProtocolError(f"Hits: {n} occluded flags for {rays} rays")
            start = tab.Vector(o) if o else 0
            occluded = np.frombuffer(reply.buffer, dtype=np.uint8, count=n, offset=start)
            if n and occluded.max() > 1:
                raise _errors.ProtocolError("Hits: an occluded flag is neither 0 nor 1")
            occluded = occluded.view(np.bool_)
    except (ValueError, struct.error) as e:  # a vector beyond the buffer
        raise _errors.ProtocolError(f"Hits: unreadable vector: {e}") from e
    return TraceReply(
        scene_id=h.SceneId(),
        frame=h.Frame(),
        mode="closest" if mode == TraceMode.Closest else "any",
        hits=hits,
        occluded=occluded,
        shape=tuple(shape),
        wait_ms=h.WaitMs(),
        trace_ms=h.TraceMs(),
    )
