"""Every error code the server sends, raised as its pathkd.Error subclass with the
message and element the README documents; the connection stays open or is closed as the
README's table says."""

from __future__ import annotations

import time

import flatbuffers
import numpy as np
import pytest

import pathkd
from pathkd import _codec
from pathkd.wire import Error as WireError
from pathkd.wire import Welcome as WireWelcome
from pathkd.wire.ErrorCode import ErrorCode
from pathkd.wire.Message import Message
from scenes import random_rays, uv_sphere

SPHERE = uv_sphere(1.0, (0, 0, 0), 8, 12)
RAYS = random_rays(200, seed=1)


@pytest.fixture
def scene(client):
    with client.create_scene([SPHERE, uv_sphere(0.2, (2, 0, 0), 4, 6)]) as s:
        yield s


def expect(cls, call, element=None, contains=None):
    with pytest.raises(cls) as info:
        call()
    e = info.value
    assert isinstance(e, pathkd.Error) and type(e) is cls
    assert e.code == cls.code and e.code_name == cls.__name__
    if element is not None:
        assert e.element == element, str(e)
    if contains is not None:
        assert contains in e.message, str(e)
    return e


def still_serves(scene, frame=None):
    result = scene.cast_rays(RAYS, min_frame=0)
    if frame is not None:
        assert result.frame == frame
    assert np.isfinite(result["t_hit"]).any()
    return result


def wait_closed(client, seconds=10.0):
    deadline = time.monotonic() + seconds
    while not client.closed and time.monotonic() < deadline:
        time.sleep(0.01)
    return client.closed


# --- the mapping ------------------------------------------------------------------------


def test_every_schema_code_has_its_class():
    codes = {k: v for k, v in vars(ErrorCode).items() if not k.startswith("_") and k != "None_"}
    assert len(codes) == 14
    for name, value in codes.items():
        cls = getattr(pathkd, name)
        assert issubclass(cls, pathkd.Error) and cls.code == value
        e = pathkd._errors.error_for(value, "m", 7, 3)
        assert type(e) is cls and (e.message, e.element, e.request_id) == ("m", 7, 3)
    unknown = pathkd._errors.error_for(555, "newer server")
    assert type(unknown) is pathkd.Error and unknown.code == 555


def test_error_reply_decodes_to_its_class():
    """DeviceError cannot be provoked from outside (the OpenCL build or trace must fail):
    its reply is decoded here from bytes the generated builder makes."""
    b = flatbuffers.Builder(128)
    msg = b.CreateString("the OpenCL build failed")
    WireError.ErrorStart(b)
    WireError.ErrorAddCode(b, ErrorCode.DeviceError)
    WireError.ErrorAddMessage(b, msg)
    WireError.ErrorAddElement(b, 4)
    head = _codec._finish(b, 9, Message.Error, WireError.ErrorEnd(b))
    reply = _codec.Reply(bytearray(b.Bytes[head:]))
    with pytest.raises(pathkd.DeviceError) as info:
        _codec.decode_hits(reply, 1, 0, 0, ())
    assert (info.value.message, info.value.element, info.value.request_id) == (
        "the OpenCL build failed",
        4,
        9,
    )


# --- InvalidArgument ----------------------------------------------------------------------


def test_nan_inf_and_far_coordinates(client, scene):
    v, t = SPHERE
    bad = v.copy()
    bad[17, 1] = np.nan
    expect(pathkd.InvalidArgument, lambda: client.create_scene([(v, t), (bad, t)]), 17, "mesh 1")
    bad = v.copy()
    bad[9, 2] = np.inf
    expect(pathkd.InvalidArgument, lambda: scene.update(positions={0: bad}), 9, "mesh 0")
    # Finite but beyond +-1e18: refused too (README, "Limits and validation").
    bad = v.copy()
    bad[4, 0] = -2e18
    expect(pathkd.InvalidArgument, lambda: client.create_scene([(bad, t)]), 4, "1e18")
    expect(pathkd.InvalidArgument, lambda: scene.update(positions={0: bad}), 4, "1e18")
    still_serves(scene, 0)


def test_refused_far_update_changes_nothing(client):
    """A refused UpdateFrame changes nothing, and its frame number may be sent again."""
    v, t = SPHERE
    with client.create_scene([(v, t), (v + 3, t)]) as s:
        before = s.cast_rays(RAYS)
        far = v + 3
        far[2, 1] = 5e18
        expect(
            pathkd.InvalidArgument,
            lambda: s.update(positions={0: v * 0.5, 1: far}, frame=1),
            2,
            "mesh 1",
        )
        assert s.update(transforms={1: np.eye(4)}, frame=1).frame == 1
        after = s.cast_rays(RAYS)
        assert after.frame == 1
        np.testing.assert_array_equal(after["t_hit"], before["t_hit"])


def test_index_and_count_errors(client, scene):
    v, t = SPHERE
    out_of_range = t.copy()
    out_of_range[5, 1] = len(v)
    e = expect(pathkd.InvalidArgument, lambda: client.create_scene([(v, out_of_range)]), 16)
    assert "triangle 5" in e.message
    flat = t.reshape(-1)[:-1]  # not a multiple of 3
    expect(pathkd.InvalidArgument, lambda: client.create_scene([(v, t), (v, flat)]), 1)
    expect(
        pathkd.InvalidArgument,
        lambda: client.create_scene([(v.reshape(-1)[:-2], t)]),
        0,
        "multiple of 3",
    )
    expect(pathkd.InvalidArgument, lambda: scene.update(positions={0: v[:-1]}), 0, "mesh 0")
    expect(pathkd.InvalidArgument, lambda: scene.update(positions={5: v}), 5, "out of range")
    expect(pathkd.InvalidArgument, lambda: scene.update(transforms={2: np.eye(4)}), 2)
    still_serves(scene, 0)


def test_create_scene_without_meshes(client):
    expect(pathkd.InvalidArgument, lambda: client.create_scene([]), -1, "at least one mesh")


def test_mesh_named_twice_and_transform_of_wrong_size(client, scene):
    v, _ = SPHERE
    twice = lambda rid: _codec.encode_update_frame(rid, scene.id, 1, [(0, v), (0, v)], [])
    e = expect(
        pathkd.InvalidArgument,
        lambda: client.submit(twice, _codec.decode_frame_built).result(60),
        0,
        "named twice",
    )
    assert e.request_id is not None and e.request_id > 0
    eleven = np.ones(11, np.float32)
    short = lambda rid: _codec.encode_update_frame(rid, scene.id, 1, [], [(1, eleven)])
    expect(
        pathkd.InvalidArgument,
        lambda: client.submit(short, _codec.decode_frame_built).result(60),
        1,
        "11 floats",
    )
    still_serves(scene, 0)


def test_nan_transform_names_the_element_on_create_and_update(client, scene):
    v, t = SPHERE
    m = np.hstack([np.eye(3), np.zeros((3, 1))]).astype(np.float32)
    m[1, 3] = np.nan  # element 7 of the row-major 3x4
    expect(pathkd.InvalidArgument, lambda: client.create_scene([(v, t), (v, t, m)]), 7, "mesh 1")
    expect(pathkd.InvalidArgument, lambda: scene.update(transforms={1: m}), 7, "mesh 1")
    still_serves(scene, 0)


def test_frame_numbers_must_increase(scene):
    assert scene.update(transforms={1: np.eye(4)}, frame=5).frame == 5
    expect(pathkd.InvalidArgument, lambda: scene.update(frame=5), 5, "does not follow")
    expect(pathkd.InvalidArgument, lambda: scene.update(frame=3), 3)
    assert scene.update().frame == 6
    still_serves(scene, 6)


def test_bad_rays(client, scene):
    rays = RAYS.copy()
    rays[9, 5] = np.nan
    expect(pathkd.InvalidArgument, lambda: scene.cast_rays(rays), 9, "ray 9")
    rays = RAYS.copy()
    rays[3, 0] = -np.inf
    expect(pathkd.InvalidArgument, lambda: scene.test_occlusions(rays), 3)
    rays = RAYS.copy()
    rays[1, 3] = np.nan  # tmin NaN (tmax = inf is fine)
    expect(pathkd.InvalidArgument, lambda: scene.cast_rays(rays), 1)
    # The element is the flat ray index for shaped rays.
    six = np.zeros((4, 5, 6), np.float32)
    six[..., 5] = -1
    six[2, 3, 0] = np.nan
    expect(pathkd.InvalidArgument, lambda: scene.cast_rays(six), 13)
    # 13 floats are not whole rays: element = the whole rays (1).
    floats = np.full(13, 0.5, np.float32)
    odd = lambda rid: _codec.encode_trace_rays(rid, scene.id, floats, 0, 0)
    expect(
        pathkd.InvalidArgument,
        lambda: client.submit(odd, lambda r: r.expect(Message.Hits)).result(60),
        1,
        "multiple of 8",
    )
    mode = lambda rid: _codec.encode_trace_rays(rid, scene.id, RAYS.reshape(-1), 7, 0)
    expect(
        pathkd.InvalidArgument,
        lambda: client.submit(mode, lambda r: r.expect(Message.Hits)).result(60),
        7,
        "mode",
    )
    still_serves(scene, 0)


def test_second_hello(client):
    expect(pathkd.InvalidArgument, lambda: client.hello("again"), -1, "already")
    client.stats()  # still open


# --- NotFound, FrameUnavailable --------------------------------------------------------


def test_unknown_and_dropped_scenes(client, scene):
    other = client.create_scene([SPHERE])
    other.drop()
    for call in (
        lambda: other.cast_rays(RAYS),
        lambda: other.update(),
        lambda: other.drop(),
        lambda: other.test_occlusions(RAYS),
    ):
        expect(pathkd.NotFound, call, other.id, f"scene {other.id}")
    missing = lambda rid: _codec.encode_drop_scene(rid, 10**12)
    expect(
        pathkd.NotFound,
        lambda: client.submit(missing, _codec.decode_scene_dropped).result(60),
        10**12,
    )
    still_serves(scene, 0)


def test_frame_that_will_never_be_built(scene):
    expect(pathkd.FrameUnavailable, lambda: scene.cast_rays(RAYS, min_frame=3), 3, "frame 3")
    still_serves(scene, 0)


# --- framing and protocol ----------------------------------------------------------------


def test_malformed_body_keeps_the_connection(client, scene):
    body = bytes((i * 37 + 11) % 256 for i in range(40))
    e = expect(
        pathkd.MalformedMessage,
        lambda: client.send_raw(len(body).to_bytes(4, "little") + body).result(60),
        -1,
        "verification",
    )
    assert e.request_id == 0
    still_serves(scene, 0)


def test_reply_type_sent_as_request(client, scene):
    def welcome(rid):
        b = flatbuffers.Builder(128)
        name = b.CreateString("not a request")
        WireWelcome.WelcomeStart(b)
        WireWelcome.WelcomeAddServerVersion(b, name)
        return _codec._output(b, rid, Message.Welcome, WireWelcome.WelcomeEnd(b))

    e = expect(
        pathkd.UnknownMessage,
        lambda: client.submit(welcome, lambda r: r.expect(Message.Welcome)).result(60),
        Message.Welcome,
        "not a request",
    )
    assert e.request_id > 0
    still_serves(scene, 0)


@pytest.mark.parametrize("prefix, element", [(3, 3), (0x7FFFFFFF, 0x7FFFFFFF)])
def test_bad_length_prefix_closes(server, prefix, element):
    with server.connect() as c:
        data = prefix.to_bytes(4, "little") + b"\x01\x02\x03"
        expect(pathkd.BadFrame, lambda: c.send_raw(data).result(60), element)
        assert wait_closed(c)
        with pytest.raises(pathkd.ConnectionClosed):
            c.stats()
    with server.connect() as other:  # other connections are unaffected
        other.stats()


def test_request_before_hello_closes(server):
    with pathkd.Client(server.address, timeout=60) as c:
        expect(pathkd.HelloRequired, c.stats, -1, "Hello")
        assert wait_closed(c)
        with pytest.raises(pathkd.ConnectionClosed):
            c.create_scene([SPHERE])


def test_protocol_mismatch_closes(server):
    with pathkd.Client(server.address, timeout=60) as c:
        expect(pathkd.ProtocolMismatch, lambda: c.hello(protocol_version=2), 2, "version 2")
        assert wait_closed(c)


def test_auth_token(start_server, tmp_path):
    token = tmp_path / "token"
    token.write_text("s3cret \n")  # trailing whitespace is stripped
    s = start_server("--auth-token-file", str(token))
    for wrong in (None, "s3creT", "s3cret "):
        with pytest.raises(pathkd.Unauthorized) as info:
            s.connect(auth_token=wrong)
        assert "auth token" in info.value.message
    with s.connect(auth_token="s3cret") as c:
        assert c.stats().errors.get("Unauthorized") == 3


# --- limits ---------------------------------------------------------------------------


def test_limits(start_server):
    s = start_server(
        "--max-rays", "100",
        "--max-triangles", "500",
        "--max-meshes", "2",
        "--max-scenes", "2",
        "--max-message-bytes", "65536",
    )  # fmt: skip
    with s.connect() as c:
        limits = c.welcome.limits
        assert (limits.max_rays_per_batch, limits.max_triangles_per_scene) == (100, 500)
        assert (limits.max_meshes_per_scene, limits.max_scenes_per_connection) == (2, 2)
        assert limits.max_message_bytes == 65536
        small = uv_sphere(1.0, (0, 0, 0), 6, 8)  # 96 triangles
        scene = c.create_scene([small])
        expect(pathkd.LimitExceeded, lambda: scene.cast_rays(RAYS[:101]), 100, "101 rays")
        assert scene.cast_rays(RAYS[:100])["t_hit"].shape == (100,)
        big = uv_sphere(1.0, (0, 0, 0), 12, 12)  # 288 triangles
        expect(pathkd.LimitExceeded, lambda: c.create_scene([small, big, big]), 2, "3 meshes")
        expect(pathkd.LimitExceeded, lambda: c.create_scene([big, big]), 1, "mesh 1")
        c.create_scene([small])
        expect(pathkd.LimitExceeded, lambda: c.create_scene([small]), 2, "2 scenes")
        # A request over max_message_bytes is refused by the client: the server would
        # close the connection (BadFrame) without reading it.
        e = expect(pathkd.LimitExceeded, lambda: scene.cast_rays(random_rays(3000, 2)))
        assert e.request_id is None and e.element > 65536
        scene.cast_rays(RAYS[:10])  # the connection is still open


def test_connection_limit(start_server):
    s = start_server("--max-connections", "1")
    with s.connect() as first:
        refused = pathkd.Client(s.address, timeout=60)
        try:
            assert wait_closed(refused)  # the server sends an Error and closes at once
            with pytest.raises(pathkd.LimitExceeded) as info:
                refused.hello()
            assert info.value.element == 1
        finally:
            refused.close()
        first.stats()
