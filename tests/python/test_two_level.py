"""Two-level scenes from Python (issue 12): a mesh's motion and instance_of, the refusals
of updates a motion forbids, the instance limit, and the new TreeStats and Limits fields.

The refusals and limits are the server's wire checks. test_hits_equal_the_flattened_scene
needs the two-level engine (instances traced with their own transforms)."""

from __future__ import annotations

import numpy as np
import pytest

import pathkd
from scenes import grid, random_rays, uv_sphere

SPHERE = uv_sphere(1.0, (0, 0.2, 0), 8, 12)
SMALL = uv_sphere(0.4, (0, 0, 0), 6, 10)
GROUND = grid(8, 4.0, -1.0)
RAYS = random_rays(400, seed=3)


def affine(degrees: float, scale, move) -> np.ndarray:
    """Rotation about z, then a diagonal scale (a negative entry mirrors), then a move."""
    a = np.radians(degrees)
    r = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    return np.hstack([np.diag(scale) @ r, np.reshape(move, (3, 1))])


def mixed_meshes():
    """0 deforming sphere, 1 static ground, 2 rigid small sphere, 3 rigid instance of 2,
    4 static mirrored instance of 2."""
    return [
        SPHERE,
        {"vertices": GROUND[0], "triangles": GROUND[1], "motion": "static"},
        pathkd.Mesh(SMALL[0], SMALL[1], affine(0, (1, 1, 1), (1.3, 0.1, 0.9)), motion="rigid"),
        {"instance_of": 2, "transform": affine(35, (1.5, 0.6, 1), (-1.2, 0.3, 1.0)),
         "motion": "rigid"},
        pathkd.Mesh(instance_of=2, transform=affine(-60, (-1, 1, 1), (0.2, -0.4, -1.4)),
                    motion="static"),
    ]  # fmt: skip


def expect_invalid(call, mesh: int):
    with pytest.raises(pathkd.InvalidArgument) as info:
        call()
    assert info.value.element == mesh, str(info.value)
    assert f"mesh {mesh}" in info.value.message, str(info.value)


def test_motions_and_instances_are_recorded(client):
    with client.create_scene(mixed_meshes()) as s:
        assert s.motions == ("deforming", "static", "rigid", "rigid", "static")
        assert s.instance_of == (-1, -1, -1, 2, 2)
        assert s.vertex_counts[3] == 0 and s.vertex_counts[4] == 0
        stats = s.last_built.stats
        assert isinstance(stats.rebuilt_triangles, int) and isinstance(stats.instances, int)


def test_forbidden_updates_are_refused_and_change_nothing(client):
    with client.create_scene(mixed_meshes()) as s:
        before = s.cast_rays(RAYS)["t_hit"].copy()
        expect_invalid(lambda: s.update(positions={2: SMALL[0]}), 2)  # rigid
        expect_invalid(lambda: s.update(positions={1: GROUND[0]}), 1)  # static
        expect_invalid(lambda: s.update(positions={3: SMALL[0]}), 3)  # an instance
        expect_invalid(lambda: s.update(transforms={1: np.eye(4)}), 1)  # static
        expect_invalid(lambda: s.update(transforms={4: np.eye(4)}), 4)  # static instance
        # Valid entries beside a forbidden one are not applied either.
        moved = SPHERE[0] * 1.1
        expect_invalid(
            lambda: s.update(positions={0: moved}, transforms={2: np.eye(4), 1: np.eye(4)}), 1
        )
        after = s.cast_rays(RAYS)
        assert after.frame == 0
        np.testing.assert_array_equal(after["t_hit"], before)
        # What the motions allow builds.
        built = s.update(positions={0: moved}, transforms={2: np.eye(4), 3: np.eye(4)})
        assert built.frame > 0  # refused updates used up frame numbers of this object


def test_bad_meshes_are_refused(client):
    def create(meshes):
        return lambda: client.create_scene(meshes)

    expect_invalid(create([SPHERE, {"instance_of": 5}]), 1)  # out of range
    expect_invalid(create([{"instance_of": 1}, SPHERE]), 0)  # a forward reference
    with client.create_scene([SMALL, {"instance_of": 0}, {"instance_of": 1}]):
        pass  # an instance of an instance: mesh 0's geometry again
    expect_invalid(create([SPHERE, pathkd.Mesh(SMALL[0], SMALL[1], instance_of=0)]), 1)
    with pytest.raises(ValueError, match="motion"):
        client.create_scene([pathkd.Mesh(SMALL[0], SMALL[1], motion="wobbly")])
    with pytest.raises(ValueError, match="instance"):
        client.create_scene([pathkd.Mesh()])
    with pytest.raises(ValueError, match="instance_of"):
        client.create_scene([SPHERE, {"instance_of": -3}])
    assert client.outstanding == 0


def test_instance_limit_and_stored_triangles(start_server):
    s = start_server("--max-instances", "3", "--max-triangles", "300")
    with s.connect() as c:
        assert c.welcome.limits.max_instances_per_scene == 3
        small = uv_sphere(0.3, (0, 0, 0), 10, 12)  # 240 triangles
        # 240 stored, 960 instanced: within the triangle limit, which counts what is stored.
        instances = [{"instance_of": 0, "transform": affine(10 * k, (1, 1, 1), (k, 0, 0))}
                     for k in range(3)]  # fmt: skip
        with c.create_scene([small, *instances]):
            pass
        with pytest.raises(pathkd.LimitExceeded) as info:
            c.create_scene([small, *instances, {"instance_of": 0}])
        assert info.value.element == 3
        with pytest.raises(pathkd.LimitExceeded):
            c.create_scene([small, small])  # 480 stored


def test_default_instance_limit(client):
    assert client.welcome.limits.max_instances_per_scene == 65536


def test_hits_equal_the_flattened_scene(client):
    meshes = mixed_meshes()

    def world(vertices, transform):
        t = np.asarray(transform, np.float32)
        return (vertices.astype(np.float32) @ t[:, :3].T + t[:, 3]).astype(np.float32)

    flat = [
        SPHERE,
        GROUND,
        (world(SMALL[0], meshes[2].transform), SMALL[1]),
        (world(SMALL[0], meshes[3]["transform"]), SMALL[1]),
        (world(SMALL[0], meshes[4].transform), SMALL[1]),
    ]
    rays = random_rays(4000, seed=8)
    with client.create_scene(meshes) as two, client.create_scene(flat) as one:
        a, b = one.cast_rays(rays), two.cast_rays(rays)
        hit = np.isfinite(a["t_hit"])
        assert hit.sum() > len(rays) // 4
        assert (np.isfinite(b["t_hit"]) != hit).sum() * 200 <= len(rays)
        both = hit & np.isfinite(b["t_hit"])
        np.testing.assert_array_equal(a["geometry_ids"][both], b["geometry_ids"][both])
        np.testing.assert_allclose(
            a["t_hit"][both], b["t_hit"][both], rtol=1e-4, atol=1e-4
        )
        assert (a["primitive_ids"][both] != b["primitive_ids"][both]).sum() * 200 <= len(rays)
