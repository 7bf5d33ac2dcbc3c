"""Meshes and rays made in numpy, and the file formats of pathkd-trace (README,
"pathkd-trace"): OBJ meshes, RAYS (8 float32 per ray) and OUT (16 bytes per ray)."""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Tuple

import numpy as np

OUT_DTYPE = np.dtype([("t", "<f4"), ("prim", "<u4"), ("u", "<f4"), ("v", "<f4")])


def uv_sphere(radius: float, center, rings: int, segments: int) -> Tuple[np.ndarray, np.ndarray]:
    """A UV sphere: 2 * rings * segments triangles (poles as fans of degenerate-free quads)."""
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    v = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    v = (radius * v.reshape(-1, 3) + np.asarray(center)).astype(np.float32)
    i, j = np.meshgrid(np.arange(rings), np.arange(segments), indexing="ij")
    a = i * segments + j
    b = i * segments + (j + 1) % segments
    c = a + segments
    d = b + segments
    tris = np.concatenate([np.stack([a, c, b], -1), np.stack([b, c, d], -1)]).reshape(-1, 3)
    return v, tris.astype(np.uint32)


def grid(n: int, size: float, height: float) -> Tuple[np.ndarray, np.ndarray]:
    """An n x n grid of quads in the z = height plane, side `size`, centred."""
    xs = np.linspace(-size / 2, size / 2, n + 1, dtype=np.float64)
    x, y = np.meshgrid(xs, xs, indexing="ij")
    v = np.stack([x, y, np.full_like(x, height)], -1).reshape(-1, 3).astype(np.float32)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = i * (n + 1) + j
    b = a + 1
    c = a + (n + 1)
    d = c + 1
    tris = np.concatenate([np.stack([a, c, b], -1), np.stack([b, c, d], -1)]).reshape(-1, 3)
    return v, tris.astype(np.uint32)


def ripple(vertices: np.ndarray, frame: int) -> np.ndarray:
    """The vertices pushed along their position by a wave that moves with the frame."""
    v = vertices.astype(np.float64)
    bump = 1.0 + 0.08 * np.sin(5.0 * v[:, 2:3] + 0.7 * frame) * np.cos(3.0 * v[:, 0:1])
    return (v * bump).astype(np.float32)


def random_rays(count: int, seed: int, radius: float = 3.0) -> np.ndarray:
    """(count, 8) rays from a shell of `radius` towards jittered points near the origin,
    with a mix of unbounded, bounded (tmax cuts some short) and offset-start rays, and a
    tenth pointing away (misses)."""
    rng = np.random.default_rng(seed)
    o = rng.normal(size=(count, 3))
    o *= radius / np.linalg.norm(o, axis=1, keepdims=True)
    target = rng.uniform(-0.8, 0.8, size=(count, 3))
    d = target - o
    d *= rng.uniform(0.5, 2.0, size=(count, 1))  # directions of any length
    away = rng.random(count) < 0.1
    d[away] = -d[away]
    rays = np.empty((count, 8), np.float32)
    rays[:, 0:3] = o
    rays[:, 4:7] = d
    rays[:, 3] = np.where(rng.random(count) < 0.2, rng.uniform(0.0, 0.6, count), 0.0)
    rays[:, 7] = np.where(rng.random(count) < 0.2, rng.uniform(0.3, 1.0, count), np.inf)
    return rays


def write_obj(path: Path, vertices: np.ndarray, triangles: np.ndarray) -> None:
    """An OBJ whose coordinates read back as the same float32 values (9 digits)."""
    with open(path, "w") as f:
        np.savetxt(f, np.asarray(vertices, np.float32).astype(np.float64), fmt="v %.9g %.9g %.9g")
        np.savetxt(f, np.asarray(triangles, np.int64) + 1, fmt="f %d %d %d")


def write_rays(path: Path, rays8: np.ndarray) -> None:
    np.ascontiguousarray(rays8, dtype="<f4").tofile(path)


def read_out(path: Path) -> np.ndarray:
    return np.fromfile(path, dtype=OUT_DTYPE)


def run_trace(exe: Path, tmp: Path, vertices, triangles, rays8, mode: str = "closest") -> np.ndarray:
    """pathkd-trace on the mesh and rays; its OUT records."""
    mesh, rays, out = tmp / "mesh.obj", tmp / "rays.bin", tmp / f"out-{mode}.bin"
    write_obj(mesh, vertices, triangles)
    write_rays(rays, rays8)
    proc = subprocess.run(
        [str(exe), str(mesh), str(rays), str(out), "--mode", mode, "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, f"pathkd-trace failed ({proc.returncode}): {proc.stderr}"
    records = read_out(out)
    assert records.shape == (len(rays8),)
    return records
