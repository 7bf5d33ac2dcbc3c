"""The client's own behaviour: argument forms, result shapes and types, zero-copy
buffers, frames, timeouts, context managers, and a server that breaks the protocol."""

from __future__ import annotations

import socket
import struct
import threading
import time
from pathlib import Path

import flatbuffers
import numpy as np
import pytest

import pathkd
from pathkd import _codec
from pathkd.wire import SceneDropped as WireSceneDropped
from pathkd.wire import TraceRays as WireTraceRays
from pathkd.wire.Envelope import Envelope
from pathkd.wire.Message import Message
from scenes import grid, random_rays, uv_sphere

REPO = Path(__file__).resolve().parents[2]
TRIANGLE = (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32), np.array([[0, 1, 2]]))


def test_welcome_and_stats(client):
    w = client.welcome
    assert w.protocol_version == 1 and w.server_version and w.device
    assert w.limits.max_rays_per_batch > 0 and w.limits.max_pipelined_requests > 0
    assert w.limits.max_memory_bytes > 0  # the server's memory budget
    before = client.stats()
    assert before.memory_budget_bytes == w.limits.max_memory_bytes
    assert 0 < before.memory_bytes_in_use < before.memory_budget_bytes
    with client.create_scene([TRIANGLE]) as s:
        s.cast_rays(np.zeros((0, 6), np.float32))
        s.cast_rays(random_rays(123, 1))
    after = client.stats()
    assert after.rays_traced - before.rays_traced == 123
    assert after.frames_built > before.frames_built and after.uptime_s >= before.uptime_s
    assert after.connections_open >= 1


def test_result_layout_like_open3d(client):
    v, t = TRIANGLE
    with client.create_scene([(v, t)]) as s:
        rays = np.array([[0.25, 0.5, 2, 0, 0, -1], [3, 3, 2, 0, 0, -1]], np.float32)
        r = s.cast_rays(rays)
        assert set(r) == {"t_hit", "geometry_ids", "primitive_ids", "primitive_uvs"}
        assert r["t_hit"].dtype == np.float32 and r["primitive_uvs"].dtype == np.float32
        assert r["geometry_ids"].dtype == np.uint32 and r["primitive_ids"].dtype == np.uint32
        np.testing.assert_allclose(r["t_hit"][0], 2.0, rtol=1e-6)
        assert r["t_hit"][1] == np.inf
        assert list(r["geometry_ids"]) == [0, pathkd.INVALID_ID]
        assert list(r["primitive_ids"]) == [0, pathkd.INVALID_ID]
        np.testing.assert_allclose(r["primitive_uvs"][0], [0.25, 0.5], atol=1e-6)
        assert r.frame == 0 and r.scene_id == s.id
        # Zero-copy: every array is a view of the one reply buffer.
        for name in ("t_hit", "geometry_ids", "primitive_uvs"):
            assert not r[name].flags.owndata
            assert np.may_share_memory(r[name], r["primitive_ids"])
        occluded = s.test_occlusions(rays)
        assert occluded.dtype == np.bool_ and list(occluded) == [True, False]
        # tnear/tfar bound 6-column rays, like Open3D's test_occlusions.
        assert list(s.test_occlusions(rays, tfar=1.5)) == [False, False]
        assert list(s.test_occlusions(rays, tnear=2.5)) == [False, False]
        assert list(s.test_occlusions(rays, tnear=1.5, tfar=2.5)) == [True, False]
        empty = s.cast_rays(np.zeros((0, 8), np.float32))
        assert empty["t_hit"].shape == (0,) and empty["primitive_uvs"].shape == (0, 2)
        assert s.test_occlusions(np.zeros((2, 0, 6))).shape == (2, 0)


def test_eight_column_rays_carry_their_interval(client):
    with client.create_scene([TRIANGLE]) as s:
        ray = [0.25, 0.25, 2, 0, 0, 0, -2, np.inf]  # |d| = 2: hit at t = 1
        cut = [0.25, 0.25, 2, 0, 0, 0, -2, 0.9]
        late = [0.25, 0.25, 2, 1.1, 0, 0, -2, np.inf]
        t = s.cast_rays(np.array([ray, cut, late], np.float32))["t_hit"]
        assert t[0] == pytest.approx(1.0) and np.isinf(t[1:]).all()
        with pytest.raises(ValueError, match="tnear/tfar"):
            s.test_occlusions(np.array([ray], np.float32), tfar=1.0)


def test_rays_are_sent_without_a_copy():
    rays = random_rays(1000, 3)
    floats, shape = pathkd._client._rays8(rays, None, None)
    assert shape == (1000,) and np.shares_memory(floats, rays)
    buffers = _codec.encode_trace_rays(5, 42, floats, 1, 7)
    assert len(buffers) == 2 and np.shares_memory(np.frombuffer(buffers[1], np.float32), rays)
    # The header and the caller's array make one valid size-prefixed Envelope.
    for n_floats in (8000, 13, 0):  # 13: padded to keep the 8-byte alignment
        data = floats[:n_floats]
        whole = bytearray(b"".join(bytes(b) for b in _codec.encode_trace_rays(5, 42, data, 1, 7)))
        (size,) = struct.unpack_from("<I", whole)
        assert size == len(whole) - 4 and len(whole) % 8 == 0
        env = Envelope.GetRootAs(whole, 4)
        assert Envelope.EnvelopeBufferHasIdentifier(whole, 0, size_prefixed=True)
        assert (env.RequestId(), env.MessageType()) == (5, Message.TraceRays)
        msg = WireTraceRays.TraceRays()
        table = env.Message()
        msg.Init(table.Bytes, table.Pos)
        assert (msg.SceneId(), msg.Mode(), msg.MinFrame(), msg.RaysLength()) == (42, 1, 7, n_floats)
        if n_floats:
            np.testing.assert_array_equal(msg.RaysAsNumpy(), data)
            start = msg._tab.Vector(msg._tab.Offset(6))
            assert start % 8 == 0  # relative to the buffer start, prefix included


def test_six_column_rays_of_any_layout_convert_exactly():
    rng = np.random.default_rng(0)
    six = rng.normal(size=(1000, 6)).astype(np.float32)
    for src in (six, six.astype(np.float64), np.asfortranarray(six), six[::2], six.reshape(10, 100, 6)):
        floats, shape = pathkd._client._rays8(src, 0.5, 7.0)
        rays = floats.reshape(-1, 8)
        flat = np.asarray(src, np.float32).reshape(-1, 6)
        assert shape == src.shape[:-1]
        np.testing.assert_array_equal(rays[:, 0:3], flat[:, 0:3])
        np.testing.assert_array_equal(rays[:, 4:7], flat[:, 3:6])
        assert (rays[:, 3] == 0.5).all() and (rays[:, 7] == 7.0).all()


def test_mesh_forms_and_conversions(client):
    v, t = uv_sphere(1.0, (0, 0, 0), 6, 8)
    rays = random_rays(300, 6)
    with client.create_scene([(v, t)]) as s:
        expected = s.cast_rays(rays)["t_hit"].copy()

    class Trimeshlike:
        vertices = v.astype(np.float64)
        faces = t.astype(np.int64)

    forms = [
        pathkd.Mesh(v, t),
        {"vertices": v.tolist(), "triangles": t.tolist()},
        Trimeshlike(),
        (v.reshape(-1), t.reshape(-1), np.eye(4)),
        (v, t, np.hstack([np.eye(3), np.zeros((3, 1))])),
    ]
    for form in forms:
        with client.create_scene([form]) as s:
            np.testing.assert_array_equal(s.cast_rays(rays)["t_hit"], expected)
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        client.create_scene([(v[:, :2], t)])
    with pytest.raises(TypeError, match="integer"):
        client.create_scene([(v, t.astype(np.float32))])
    with pytest.raises(ValueError, match="negative"):
        client.create_scene([(v, t.astype(np.int64) - 1)])
    with pytest.raises(ValueError, match="0 0 0 1"):
        client.create_scene([(v, t, np.ones((4, 4)))])
    with pytest.raises(ValueError, match="rays"):
        client.create_scene([(v, t)]).cast_rays(np.zeros((4, 7)))
    assert client.outstanding == 0  # nothing was sent for the refused arguments


def test_frames_numbered_and_traced_by_default(client):
    plane = grid(4, 4.0, 0.0)
    ray = np.array([[0.1, 0.1, 5, 0, 0, -1]], np.float32)
    with client.create_scene([plane], frame=10) as s:
        assert s.frame == 10 and s.last_built.frame == 10
        lifted = np.hstack([np.eye(3), [[0], [0], [1]]])
        s.update_async(transforms={0: lifted})  # frame 11, not waited for
        r = s.cast_rays(ray)  # traces frame 11: waits on the server for its build
        assert r.frame == 11 and r["t_hit"][0] == pytest.approx(4.0)
        assert s.update(positions={0: plane[0] + [0, 0, 2]}, frame=20).frame == 20
        assert s.cast_rays(ray)["t_hit"][0] == pytest.approx(2.0)  # positions, then transform
        bad = plane[0].copy()
        bad[0, 0] = np.nan
        with pytest.raises(pathkd.InvalidArgument):
            s.update(positions={0: bad})  # frame 21, refused
        assert s.frame == 20
        assert s.cast_rays(ray).frame == 20  # not FrameUnavailable
        assert s.update().frame == 22


def test_server_stage_times_fit_inside_the_round_trip(client):
    plane = grid(16, 4.0, 0.0)
    rays = np.tile(np.array([[0.1, 0.1, 5, 0, 0, -1]], np.float32), (1024, 1))
    with client.create_scene([plane]) as s:
        t0 = time.monotonic()
        built = s.update(positions={0: plane[0] + [0, 0, 1]})
        round_trip_ms = (time.monotonic() - t0) * 1000
        assert built.build_ms > 0 and built.wait_ms >= 0
        assert built.wait_ms + built.build_ms <= round_trip_ms
        t0 = time.monotonic()
        reply = s.trace_async(rays).result(timeout=60)
        round_trip_ms = (time.monotonic() - t0) * 1000
        assert reply.trace_ms > 0 and reply.wait_ms >= 0
        assert reply.wait_ms + reply.trace_ms <= round_trip_ms


def test_timeout_leaves_the_connection_usable(server):
    with server.connect(timeout=1e-4) as c:
        s = c.create_scene_async([uv_sphere(1.0, (0, 0, 0), 30, 40)]).result(120)
        with pytest.raises(TimeoutError):
            s.cast_rays(random_rays(100_000, 2))
        c.timeout = 120
        assert c.stats().rays_traced >= 0  # the late Hits reply went to its own future
        assert c.outstanding == 0


def test_context_managers(server):
    with server.connect() as c:
        with c.create_scene([TRIANGLE]) as s:
            s.cast_rays(np.zeros((1, 6), np.float32))
        with pytest.raises(pathkd.NotFound):
            s.cast_rays(np.zeros((1, 6), np.float32))
    assert c.closed
    with pytest.raises(pathkd.ConnectionClosed):
        c.stats()


def test_close_fails_unanswered_requests(server):
    c = server.connect()
    s = c.create_scene([uv_sphere(1.0, (0, 0, 0), 30, 40)])
    pending = [s.cast_rays_async(random_rays(50_000, k)) for k in range(3)]
    c.close()
    for f in pending:
        try:
            f.result(60)
        except pathkd.ConnectionClosed:
            pass  # those not answered before the close
    with pytest.raises(pathkd.ConnectionClosed):
        s.cast_rays(np.zeros((1, 6), np.float32))


def test_connection_refused():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with pytest.raises(OSError):
        pathkd.connect(f"127.0.0.1:{port}", timeout=5)


def test_address_forms():
    parse = pathkd._connection.parse_address
    assert parse("127.0.0.1:7878") == ("127.0.0.1", 7878)
    assert parse("[::1]:80") == ("::1", 80)
    assert parse(("localhost", 9)) == ("localhost", 9)
    for bad in ("nohost", "[::1]80", "h:port"):
        with pytest.raises(ValueError):
            parse(bad)


# --- a server that breaks the protocol ----------------------------------------------------


def fake_server(behaviour):
    """A one-connection server on a free port: behaviour(conn) after reading Hello."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)

    def serve():
        conn, _ = listener.accept()
        with conn:
            n = struct.unpack("<I", conn.recv(4, socket.MSG_WAITALL))[0]
            conn.recv(n, socket.MSG_WAITALL)
            behaviour(conn)
        listener.close()

    threading.Thread(target=serve, daemon=True).start()
    return f"127.0.0.1:{listener.getsockname()[1]}"


def reply(request_id: int) -> bytes:
    b = flatbuffers.Builder(64)
    WireSceneDropped.SceneDroppedStart(b)
    head = _codec._finish(b, request_id, Message.SceneDropped, WireSceneDropped.SceneDroppedEnd(b))
    return bytes(b.Bytes[head:])


def test_reply_out_of_order_is_a_protocol_error():
    address = fake_server(lambda conn: (conn.sendall(reply(99)), conn.recv(1)))
    c = pathkd.Client(address, timeout=30)
    with pytest.raises(pathkd.ProtocolError, match="out of order"):
        c.hello()
    assert c.closed
    c.close()


def test_truncated_reply_closes():
    address = fake_server(lambda conn: conn.sendall(reply(1)[:-3]))
    c = pathkd.Client(address, timeout=30)
    with pytest.raises(pathkd.ConnectionClosed, match="middle of a reply"):
        c.hello()
    c.close()


def test_wrong_reply_type_is_a_protocol_error():
    address = fake_server(lambda conn: (conn.sendall(reply(1)), conn.recv(1)))
    c = pathkd.Client(address, timeout=30)
    with pytest.raises(pathkd.ProtocolError, match="expected Welcome, got SceneDropped"):
        c.hello()
    c.close()


def test_generated_code_is_not_committed():
    """pathkd.wire comes from flatc at build time: installed, but not in the repository."""
    import shutil
    import subprocess

    import pathkd.wire.Envelope as generated

    assert "generated by flatc" in (Path(generated.__file__).parent / "SCHEMA").read_text()
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("not a git checkout: cannot list committed files")
    listed = subprocess.run(
        ["git", "-C", str(REPO), "ls-files", "clients/python/src/pathkd/wire"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert listed == ""


def test_reply_buffers_are_reused_only_when_no_result_refers_to_them(client):
    """Replies of 1 MiB and more come in buffers that are recycled once the last view of
    them is gone; a result still held keeps its bytes."""
    import gc

    pool = client._conn._buffers
    with client.create_scene([uv_sphere(1.0, (0, 0, 0), 16, 24)]) as s:
        rays_a, rays_b = random_rays(60_000, 1), random_rays(60_000, 2)  # 1.2 MB of hits
        kept = s.cast_rays(rays_a)
        kept_uvs = kept["primitive_uvs"]
        expected_t, expected_uv = kept["t_hit"].copy(), kept_uvs.copy()
        del kept
        for _ in range(4):  # each reply released at once: its buffer is reused
            other = s.cast_rays(rays_b)
            assert not np.array_equal(other["t_hit"], expected_t)
            del other
            gc.collect()
        assert len(pool._free) == 1
        np.testing.assert_array_equal(kept_uvs, expected_uv)  # never overwritten
        del kept_uvs
        gc.collect()
        assert len(pool._free) == 2
        again = s.cast_rays(rays_a)
        np.testing.assert_array_equal(again["t_hit"], expected_t)
        assert len(pool._free) == 1


def test_default_limits_cap_a_batch_below_max_rays(client):
    """max_rays_per_batch rays of 32 bytes fill max_message_bytes exactly with the
    defaults, so the envelope pushes such a batch over: the client refuses it unsent
    (the server would close the connection) and the connection stays open."""
    limits = client.welcome.limits
    assert limits.max_rays_per_batch * 32 == limits.max_message_bytes  # the defaults
    rays = np.zeros((limits.max_rays_per_batch, 8), np.float32)  # untouched pages
    with client.create_scene([TRIANGLE]) as s:
        with pytest.raises(pathkd.LimitExceeded) as info:
            s.cast_rays_async(rays)
        assert info.value.request_id is None
        assert info.value.element > limits.max_message_bytes
        assert client.outstanding == 0
        s.cast_rays(rays[:4])
