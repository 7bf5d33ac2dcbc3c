"""Round trips through the server equal the C++ in-process traces of pathkd-trace on the
same meshes and rays, bit for bit (t, triangle, u, v)."""

from __future__ import annotations

import numpy as np
import pytest

import pathkd
from scenes import grid, random_rays, ripple, run_trace, uv_sphere

MESHES = {
    "sphere": lambda: uv_sphere(1.0, (0.1, -0.2, 0.05), 40, 64),
    "grid": lambda: grid(48, 2.5, 0.1),
    "small-sphere": lambda: uv_sphere(0.3, (0.4, 0.4, 0.4), 6, 8),
}


def expect_equal_closest(result: pathkd.CastResult, ref: np.ndarray, offset: int = 0) -> None:
    hit = ref["prim"] != pathkd.INVALID_ID
    assert hit.any() and (~hit).any(), "the rays should both hit and miss"
    np.testing.assert_array_equal(result["t_hit"], ref["t"])
    expected_prims = np.where(hit, ref["prim"] - offset, pathkd.INVALID_ID).astype(np.uint32)
    np.testing.assert_array_equal(result["primitive_ids"], expected_prims)
    np.testing.assert_array_equal(result["primitive_uvs"][hit, 0], ref["u"][hit])
    np.testing.assert_array_equal(result["primitive_uvs"][hit, 1], ref["v"][hit])
    assert np.isinf(result["t_hit"][~hit]).all()


@pytest.mark.parametrize("name", sorted(MESHES))
def test_closest_and_any_hit_equal_pathkd_trace(name, client, trace_exe, tmp_path):
    vertices, triangles = MESHES[name]()
    rays = random_rays(6000, seed=len(name))
    ref = run_trace(trace_exe, tmp_path, vertices, triangles, rays, "closest")
    with client.create_scene([(vertices, triangles)]) as scene:
        result = scene.cast_rays(rays)
        expect_equal_closest(result, ref)
        hit = ref["prim"] != pathkd.INVALID_ID
        np.testing.assert_array_equal(
            result["geometry_ids"], np.where(hit, 0, pathkd.INVALID_ID).astype(np.uint32)
        )
        occluded = scene.test_occlusions(rays)
        assert occluded.dtype == np.bool_
        np.testing.assert_array_equal(occluded, hit)
    ref_any = run_trace(trace_exe, tmp_path, vertices, triangles, rays, "any")
    np.testing.assert_array_equal(occluded, ref_any["prim"] != pathkd.INVALID_ID)


def test_open3d_layout_equals_eight_column_rays(client, trace_exe, tmp_path):
    vertices, triangles = MESHES["sphere"]()
    rays = random_rays(3000, seed=5)
    rays[:, 3] = 0.0
    rays[:, 7] = np.inf
    ref = run_trace(trace_exe, tmp_path, vertices, triangles, rays)
    six = np.concatenate([rays[:, 0:3], rays[:, 4:7]], axis=1)
    with client.create_scene([(vertices, triangles)]) as scene:
        expect_equal_closest(scene.cast_rays(six), ref)
        # Leading dimensions are kept, float64 input is converted.
        shaped = scene.cast_rays(six.astype(np.float64).reshape(50, 60, 6))
        assert shaped["t_hit"].shape == (50, 60)
        assert shaped["primitive_uvs"].shape == (50, 60, 2)
        np.testing.assert_array_equal(shaped["t_hit"].reshape(-1), ref["t"])


def test_deformed_frame_equals_pathkd_trace_of_the_deformed_mesh(client, trace_exe, tmp_path):
    vertices, triangles = MESHES["sphere"]()
    rays = random_rays(4000, seed=11)
    with client.create_scene([(vertices, triangles)]) as scene:
        for frame in (1, 2):
            moved = ripple(vertices, frame)
            built = scene.update(positions={0: moved})
            assert built.frame == frame
            result = scene.cast_rays(rays)
            assert result.frame == frame
            expect_equal_closest(result, run_trace(trace_exe, tmp_path, moved, triangles, rays))


def test_transforms_applied_by_the_server(client, trace_exe, tmp_path):
    """A transform whose products are exact in float32 (a permutation scaled by 2, and a
    translation by integers), so the mesh pathkd-trace reads is the server's exactly."""
    vertices, triangles = MESHES["sphere"]()
    m = np.array([[0, 2, 0, 1], [0, 0, 2, -2], [2, 0, 0, 0]], np.float32)
    world = (vertices.astype(np.float64) @ m[:, :3].T.astype(np.float64) + m[:, 3]).astype(
        np.float32
    )
    rays = random_rays(4000, seed=3, radius=9.0)
    rays[:, 0:3] += np.array([1, -2, 0], np.float32)
    ref = run_trace(trace_exe, tmp_path, world, triangles, rays)
    # Given at creation...
    with client.create_scene([pathkd.Mesh(vertices, triangles, m)]) as scene:
        expect_equal_closest(scene.cast_rays(rays), ref)
    # ... and as a frame's transform (4x4 form), on a scene created untransformed.
    with client.create_scene([(vertices, triangles)]) as scene:
        homogeneous = np.vstack([m, [0, 0, 0, 1]])
        scene.update(transforms={0: homogeneous})
        expect_equal_closest(scene.cast_rays(rays), ref)


def test_two_meshes_name_their_geometry(client, trace_exe, tmp_path):
    """A scene of two meshes traces like one mesh of both (the engine numbers triangles
    mesh after mesh): geometry ids and per-mesh primitive ids follow from that."""
    sphere_v, sphere_t = MESHES["sphere"]()
    grid_v, grid_t = grid(20, 3.0, -0.9)
    both_v = np.concatenate([sphere_v, grid_v])
    both_t = np.concatenate([sphere_t, grid_t + len(sphere_v)])
    rays = random_rays(5000, seed=8)
    ref = run_trace(trace_exe, tmp_path, both_v, both_t, rays)
    with client.create_scene([(sphere_v, sphere_t), {"vertices": grid_v, "faces": grid_t}]) as s:
        assert s.num_geometries == 2
        result = s.cast_rays(rays)
    hit = ref["prim"] != pathkd.INVALID_ID
    on_grid = hit & (ref["prim"] >= len(sphere_t))
    assert on_grid.any() and (hit & ~on_grid).any()
    expected_geometry = np.where(hit, on_grid.astype(np.uint32), pathkd.INVALID_ID)
    np.testing.assert_array_equal(result["geometry_ids"], expected_geometry)
    local = np.where(on_grid, ref["prim"] - len(sphere_t), ref["prim"]).astype(np.uint32)
    np.testing.assert_array_equal(result["primitive_ids"], local)
    np.testing.assert_array_equal(result["t_hit"], ref["t"])


@pytest.mark.parametrize("refit", [False, True])
def test_bvh_scene_equals_the_kd_tree_and_pathkd_trace(refit, client, trace_exe, tmp_path):
    # structure="bvh" builds the BVH from the same construction; its closest hits equal the
    # kd-tree's (the same triangle test and tie-break) and pathkd-trace's, frame after frame.
    vertices, triangles = MESHES["sphere"]()
    rays = random_rays(5000, seed=11)
    ref = run_trace(trace_exe, tmp_path, vertices, triangles, rays, "closest")
    with client.create_scene([(vertices, triangles)], structure="bvh", refit=refit) as scene:
        assert scene.last_built.stats.structure == "bvh" and not scene.last_built.stats.refitted
        expect_equal_closest(scene.cast_rays(rays), ref)
        moved = ripple(vertices, 0.05)
        built = scene.update(positions={0: moved})
        assert built.stats.structure == "bvh"
        assert built.stats.refitted == refit
        ref_moved = run_trace(trace_exe, tmp_path, moved, triangles, rays, "closest")
        expect_equal_closest(scene.cast_rays(rays), ref_moved)
    with pytest.raises(ValueError):
        client.create_scene([(vertices, triangles)], structure="octree")
    with pytest.raises(ValueError):
        client.create_scene([(vertices, triangles)], refit=True)
