"""Plain value types of the client: meshes in, replies out."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple

import numpy as np

#: Open3D's ``RaycastingScene.INVALID_ID``: the geometry and primitive id of a miss.
INVALID_ID: int = 0xFFFFFFFF

#: The wire's ``Hit`` struct (20 bytes, little-endian), as a numpy dtype.
HIT_DTYPE = np.dtype(
    [("t", "<f4"), ("prim", "<u4"), ("u", "<f4"), ("v", "<f4"), ("mesh", "<u4")]
)
assert HIT_DTYPE.itemsize == 20


#: A mesh's motion (the wire's ``Motion``): what :meth:`Scene.update` may change of it.
MOTIONS: Tuple[str, ...] = ("deforming", "rigid", "static")


@dataclass(frozen=True)
class Mesh:
    """One mesh of a scene.

    Attributes:
        vertices: ``(N, 3)`` positions (converted to float32); ``None`` for an instance.
        triangles: ``(M, 3)`` vertex indices into this mesh (converted to uint32); ``None``
            for an instance.
        transform: ``None`` (identity), or a ``(3, 4)`` row-major affine matrix applied on
            the server (``p' = M[:, :3] @ p + M[:, 3]``); a ``(4, 4)`` matrix whose last
            row is ``0 0 0 1`` is accepted too.
        motion: ``"deforming"`` (the default: positions and transform may change each
            frame), ``"rigid"`` (the positions are fixed, the transform may change) or
            ``"static"`` (neither changes). The server refuses an update that breaks it.
        instance_of: ``None`` (or -1), or the index of an earlier mesh of the same scene,
            whose geometry this one reuses (its source's, if that is an instance), placed
            by its own transform; an instance has no vertices or triangles of its own, and
            hits on it report its own geometry id.
    """

    vertices: Any = None
    triangles: Any = None
    transform: Any = None
    motion: str = "deforming"
    instance_of: Optional[int] = None


@dataclass(frozen=True)
class Limits:
    """The server's limits (``Welcome.limits``)."""

    max_message_bytes: int
    max_rays_per_batch: int
    max_triangles_per_scene: int
    max_meshes_per_scene: int
    max_scenes_per_connection: int
    max_pipelined_requests: int
    #: The server-wide memory budget (0 from servers that do not send it).
    max_memory_bytes: int = 0
    #: Instances per scene (meshes with ``instance_of``; 0 from servers before them).
    max_instances_per_scene: int = 0


@dataclass(frozen=True)
class Welcome:
    """The server's reply to Hello."""

    protocol_version: int
    server_version: str
    device: str
    limits: Limits


@dataclass(frozen=True)
class TreeStats:
    """Figures of one built frame (the engine's ``TreeStats``)."""

    triangles: int
    nodes: int
    leaves: int
    max_depth: int
    references: int
    oversized: int
    code_bits: Tuple[int, ...]
    tree_bytes: int
    triangle_bytes: int
    peak_build_bytes: int
    build_ms: float
    structure: str = "kd"  #: ``"kd"`` or ``"bvh"``
    refitted: bool = False  #: BVH: boxes refitted from the previous frame, not rebuilt
    #: Triangles whose structure this frame built or refitted: all of them in a scene of
    #: deforming meshes only, only the deforming meshes' in a two-level scene (0 from
    #: servers before it).
    rebuilt_triangles: int = 0
    #: Two-level scenes: meshes traced through the top level.
    instances: int = 0


@dataclass(frozen=True)
class FrameBuilt:
    """A frame the server built: the reply to CreateScene or UpdateFrame.

    ``build_ms`` is the server-observed time (update and build) for UpdateFrame and the
    engine's build time for the first frame; ``wait_ms`` (UpdateFrame) the server-observed
    time from the request's receipt to its build's start, queued behind the scene's earlier
    frames and other scenes' builds (0 for the first frame, and from servers before it).
    """

    scene_id: int
    frame: int
    build_ms: float
    stats: TreeStats
    wait_ms: float = 0.0


@dataclass(frozen=True)
class ServerStats:
    """Server-wide counters since start (``StatsReply``). ``errors`` maps an error code's
    name to the number of Error replies sent with it."""

    uptime_s: float
    connections_accepted: int
    connections_open: int
    scenes_open: int
    frames_built: int
    build_ms_p50: float
    build_ms_p99: float
    rays_traced: int
    trace_ms_total: float
    rays_per_second: float
    errors: Dict[str, int]
    frames_over_budget: int
    #: Bytes charged against the server's memory budget now, and the budget.
    memory_bytes_in_use: int = 0
    memory_budget_bytes: int = 0


@dataclass(frozen=True)
class TraceReply:
    """A ``Hits`` reply as it came, before it is shaped like Open3D's results.

    Attributes:
        scene_id, frame: the scene and the frame that was traced.
        mode: ``"closest"`` or ``"any"``.
        hits: closest mode: a structured array of :data:`HIT_DTYPE` (fields ``t``,
            ``prim``, ``u``, ``v``, ``mesh``), a view of the reply's bytes; None in any mode.
        occluded: any mode: a bool array (one per ray); None in closest mode.
        shape: the leading shape of the rays that were sent.
        wait_ms: server-observed, from the request's receipt to the trace's start (waiting
            for its frame's build and a trace thread); 0 from servers before it.
        trace_ms: server-observed, the engine's trace of the batch; 0 from servers before it.
    """

    scene_id: int
    frame: int
    mode: str
    hits: Optional[np.ndarray]
    occluded: Optional[np.ndarray]
    shape: Tuple[int, ...] = field(default=())
    wait_ms: float = 0.0
    trace_ms: float = 0.0


class CastResult(dict):
    """The result of :meth:`Scene.cast_rays`: a dict of numpy arrays like Open3D's
    ``RaycastingScene.cast_rays`` (``t_hit``, ``geometry_ids``, ``primitive_ids``,
    ``primitive_uvs``), each shaped like the rays' leading dimensions; the arrays are
    zero-copy views of the reply. ``frame`` and ``scene_id`` say what was traced."""

    frame: int
    scene_id: int

    def __init__(self, arrays: Dict[str, np.ndarray], frame: int, scene_id: int) -> None:
        super().__init__(arrays)
        self.frame = frame
        self.scene_id = scene_id

    def __repr__(self) -> str:
        shape = self["t_hit"].shape if "t_hit" in self else ()
        return f"CastResult(frame={self.frame}, scene_id={self.scene_id}, rays={shape})"
