"""pathkd: Python client for pathkd-server, numpy in and out.

Animated triangle scenes live on the server, which rebuilds each scene's kd-tree on its
OpenCL device every frame; this client streams frames and batched ray queries to it. The
API follows Open3D's ``RaycastingScene``::

    import numpy as np, pathkd

    with pathkd.connect("127.0.0.1:7878") as client:
        with client.create_scene([(vertices, triangles)]) as scene:
            hits = scene.cast_rays(rays)          # (R, 6) or (R, 8) float32
            hits["t_hit"], hits["geometry_ids"], hits["primitive_ids"], hits["primitive_uvs"]
            scene.update(positions={0: moved})    # the next frame
            occluded = scene.test_occlusions(rays)

Every ``Error`` reply raises a :class:`pathkd.Error` subclass named after its code.
The wire code (``pathkd.wire``) is generated from ``proto/pathkd.fbs`` by flatc when the
package is built.
"""

from ._client import Client, Scene, connect
from ._errors import (
    BadFrame,
    ConnectionClosed,
    DeviceError,
    Error,
    FrameUnavailable,
    HelloRequired,
    InvalidArgument,
    IoError,
    LimitExceeded,
    MalformedMessage,
    NotFound,
    ParseError,
    ProtocolError,
    ProtocolMismatch,
    ShuttingDown,
    Unauthorized,
    UnknownMessage,
    ERROR_CLASSES,
)
from ._types import (
    HIT_DTYPE,
    INVALID_ID,
    MOTIONS,
    CastResult,
    FrameBuilt,
    Limits,
    Mesh,
    ServerStats,
    TraceReply,
    TreeStats,
    Welcome,
)

__version__ = "0.1.0"

__all__ = [
    "connect",
    "Client",
    "Scene",
    "Mesh",
    "CastResult",
    "TraceReply",
    "FrameBuilt",
    "TreeStats",
    "Welcome",
    "Limits",
    "ServerStats",
    "INVALID_ID",
    "HIT_DTYPE",
    "MOTIONS",
    "Error",
    "ERROR_CLASSES",
    "InvalidArgument",
    "LimitExceeded",
    "DeviceError",
    "NotFound",
    "IoError",
    "ParseError",
    "MalformedMessage",
    "UnknownMessage",
    "BadFrame",
    "HelloRequired",
    "Unauthorized",
    "ProtocolMismatch",
    "ShuttingDown",
    "FrameUnavailable",
    "ConnectionClosed",
    "ProtocolError",
]
