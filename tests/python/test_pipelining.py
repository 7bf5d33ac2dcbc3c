"""Pipelining: frames and their queries sent without waiting; replies matched in order."""

from __future__ import annotations

import asyncio
import threading

import numpy as np
import pytest

import pathkd
from scenes import grid

PLANE = grid(16, 4.0, 0.0)  # z = 0, |x|, |y| <= 2


def down_rays(n: int = 64, height: float = 10.0) -> np.ndarray:
    """(n, 6) rays from z = height straight down, inside the plane."""
    rng = np.random.default_rng(n)
    rays = np.zeros((n, 6), np.float32)
    rays[:, 0:2] = rng.uniform(-1.5, 1.5, size=(n, 2))
    rays[:, 2] = height
    rays[:, 5] = -1.0
    return rays


def lift(z: float) -> np.ndarray:
    m = np.hstack([np.eye(3), [[0.0], [0.0], [z]]])
    return m.astype(np.float32)


def test_frames_and_queries_travel_without_waiting(client):
    """300 frames, each followed by its queries, all sent before any reply is read: more
    than the server's max_pipelined_requests (256) in flight, so the server stops reading
    until replies leave, which the client's reader thread takes as they come."""
    frames = 300
    rays = down_rays()
    scene = client.create_scene([PLANE])
    sent = []  # (kind, frame, future) in send order
    completed = []
    for k in range(1, frames + 1):
        sent.append(("frame", k, scene.update_async(transforms={0: lift(0.01 * k)})))
        sent.append(("closest", k, scene.cast_rays_async(rays)))
        if k % 25 == 0:
            sent.append(("any", k, scene.test_occlusions_async(rays)))
            sent.append(("stats", k, client.stats_async()))
    assert client.welcome.limits.max_pipelined_requests < len(sent)
    for i, (_, _, future) in enumerate(sent):
        future.add_done_callback(lambda f, i=i: completed.append(i))
    stats_seen = []
    for kind, k, future in sent:
        value = future.result(120)
        if kind == "frame":
            assert value.frame == k
        elif kind == "closest":
            assert value.frame == k, "each query traces the frame sent just before it"
            np.testing.assert_allclose(value["t_hit"], 10.0 - 0.01 * k, rtol=1e-5)
            assert (value["geometry_ids"] == 0).all()
        elif kind == "any":
            assert value.all()
        else:  # answered in order, but not a barrier: counted when it is dispatched
            stats_seen.append(value.frames_built)
    # Futures completed in request order: every reply went to its own request.
    assert completed == list(range(len(sent)))
    assert client.outstanding == 0
    assert stats_seen == sorted(stats_seen)
    assert client.stats().frames_built >= frames
    assert scene.frame == frames and scene.last_built.frame == frames


def test_latest_built_frame_never_goes_back(client):
    """min_frame=0 traces whatever frame is built; along one connection the traced frame
    never decreases (README, "Frames")."""
    rays = down_rays(16)
    scene = client.create_scene([PLANE])
    futures = []
    for k in range(1, 41):
        scene.update_async(transforms={0: lift(0.02 * k)})
        futures.append(scene.cast_rays_async(rays, min_frame=0))
    seen = [f.result(120).frame for f in futures]
    assert seen == sorted(seen)
    for f in futures:
        r = f.result()
        np.testing.assert_allclose(r["t_hit"], 10.0 - 0.02 * r.frame, rtol=1e-5)


def test_refused_frame_in_the_pipeline(client):
    """A refused update fails its own future, and no query can trace its frame; once the
    refusal is known, queries trace the frames before it again."""
    rays = down_rays(8)
    scene = client.create_scene([PLANE])
    good = scene.update_async(transforms={0: lift(1.0)})
    bad_transform = lift(2.0)
    bad_transform[0, 0] = np.nan
    bad = scene.update_async(transforms={0: bad_transform})
    # Asks for frame 2 explicitly: whenever the refusal arrives, frame 2 never exists.
    query = scene.cast_rays_async(rays, min_frame=2)
    assert good.result(60).frame == 1
    with pytest.raises(pathkd.InvalidArgument):
        bad.result(60)
    with pytest.raises(pathkd.FrameUnavailable):
        query.result(60)
    after = scene.cast_rays(rays)  # the default min_frame went back to frame 1
    assert after.frame == 1 and scene.frame == 1
    np.testing.assert_allclose(after["t_hit"], 9.0, rtol=1e-5)
    assert scene.update().frame == 3  # numbering goes on past the refused 2


def test_threads_share_one_client(client):
    scenes = [client.create_scene([PLANE], frame=0) for _ in range(4)]
    for i, s in enumerate(scenes):
        s.update(transforms={0: lift(0.5 * i)})
    errors = []

    def work(i: int) -> None:
        try:
            for _ in range(25):
                r = scenes[i].cast_rays(down_rays(32))
                np.testing.assert_allclose(r["t_hit"], 10.0 - 0.5 * i, rtol=1e-5)
        except BaseException as e:  # reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert not errors, errors


def test_asyncio(client):
    scene = client.create_scene([PLANE])

    async def main():
        frames = [scene.update_async(transforms={0: lift(0.1 * k)}) for k in range(1, 6)]
        casts = [scene.cast_rays_async(down_rays(8), min_frame=k) for k in range(1, 6)]
        built = await asyncio.gather(*(asyncio.wrap_future(f) for f in frames))
        hits = await asyncio.gather(*(asyncio.wrap_future(f) for f in casts))
        return built, hits

    built, hits = asyncio.run(main())
    assert [b.frame for b in built] == [1, 2, 3, 4, 5]
    for k, h in enumerate(hits, start=1):
        assert h.frame >= k
        np.testing.assert_allclose(h["t_hit"], 10.0 - 0.1 * h.frame, rtol=1e-5)


def test_queries_queued_before_a_drop_still_answer(client):
    """DropScene answers at once; traces of the scene already sent still run and answer
    (README, "Requests and replies"); later ones get NotFound."""
    scene = client.create_scene([PLANE])
    scene.update_async(transforms={0: lift(0.5)})
    queued = [scene.cast_rays_async(down_rays(2000)) for _ in range(3)]
    dropped = scene.drop_async()
    late = scene.cast_rays_async(down_rays(8), min_frame=0)
    assert dropped.result(60) == scene.id
    for f in queued:
        r = f.result(60)
        assert r.frame == 1
        np.testing.assert_allclose(r["t_hit"], 9.5, rtol=1e-5)
    with pytest.raises(pathkd.NotFound):
        late.result(60)
