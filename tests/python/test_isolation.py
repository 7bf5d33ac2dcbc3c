"""Two clients are isolated: one's scene is NotFound to the other, exactly like an
unknown id, and closing one drops only its own scenes."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import pathkd
from scenes import random_rays, uv_sphere


def test_one_clients_scene_is_not_found_to_the_other(server):
    rays = random_rays(500, seed=4)
    with server.connect() as a, server.connect() as b:
        mine = a.create_scene([uv_sphere(1.0, (0, 0, 0), 10, 12)])
        theirs = b.create_scene([uv_sphere(0.5, (0, 0, 0), 10, 12)])
        assert mine.id != theirs.id  # ids are unique across the server
        before = mine.cast_rays(rays)
        # b addresses a's scene by its id.
        foreign = pathkd.Scene(b, mine.last_built, list(mine.vertex_counts))
        calls = {
            "trace": lambda: foreign.cast_rays(rays, min_frame=0),
            "occlusion": lambda: foreign.test_occlusions(rays, min_frame=0),
            "update": lambda: foreign.update(positions={0: np.zeros((mine.vertex_counts[0], 3))}),
            "drop": foreign.drop,
        }
        for name, call in calls.items():
            with pytest.raises(pathkd.NotFound) as info:
                call()
            assert info.value.element == mine.id, name
        # Untouched by all that.
        after = mine.cast_rays(rays)
        assert after.frame == 0
        np.testing.assert_array_equal(after["t_hit"], before["t_hit"])
        assert not np.array_equal(theirs.cast_rays(rays)["t_hit"], before["t_hit"])


def test_closing_a_client_drops_only_its_scenes(server):
    rays = random_rays(200, seed=9)
    with server.connect() as keeper:
        kept = keeper.create_scene([uv_sphere(1.0, (0, 0, 0), 8, 8)])
        expected = kept.cast_rays(rays)["t_hit"].copy()
        base = keeper.stats().scenes_open
        leaver = server.connect()
        for _ in range(3):
            leaver.create_scene([uv_sphere(1.0, (0, 0, 0), 8, 8)])
        assert keeper.stats().scenes_open == base + 3
        leaver.close()
        deadline = time.monotonic() + 30
        while keeper.stats().scenes_open != base and time.monotonic() < deadline:
            time.sleep(0.05)
        assert keeper.stats().scenes_open == base
        np.testing.assert_array_equal(kept.cast_rays(rays)["t_hit"], expected)


def test_clients_in_parallel_see_their_own_scenes(server):
    rays = random_rays(1000, seed=12)
    results = {}

    def run(radius: float) -> None:
        with server.connect() as c:
            s = c.create_scene([uv_sphere(radius, (0, 0, 0), 12, 16)])
            results[radius] = [s.cast_rays(rays)["t_hit"].copy() for _ in range(5)]

    threads = [threading.Thread(target=run, args=(r,)) for r in (0.5, 1.0)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert set(results) == {0.5, 1.0}
    for radius, runs in results.items():
        for r in runs[1:]:
            np.testing.assert_array_equal(r, runs[0])
    assert not np.array_equal(results[0.5][0], results[1.0][0])
