#!/usr/bin/env python3
"""Animate a mesh on pathkd-server, cast a camera's rays each frame, save depth images.

    python3 animated_depth.py --spawn-server build/server/pathkd-server --frames 8
    python3 animated_depth.py bunny.ply --server 127.0.0.1:7878 --out depth/

The mesh is read with trimesh or meshio when one of them is installed (any format they
read); without a file, or without either reader, a procedural torus is made in numpy.
Each frame deforms the mesh (a travelling wave, sent as new positions) and spins it (a
rigid transform, 12 floats), while a small sphere orbits it (a transform only). Frames
are pipelined: frame k+1 and its rays are sent before frame k's hits are read, and each
query traces the frame sent just before it. Depth images are written with matplotlib.
"""

from __future__ import annotations

import argparse
import collections
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Optional, Tuple

import numpy as np

import pathkd


def load_mesh(path: Optional[str]) -> Tuple[np.ndarray, np.ndarray, str]:
    """(vertices, triangles, how it was made)."""
    if path:
        try:
            import trimesh

            mesh = trimesh.load(path, force="mesh")
            return np.asarray(mesh.vertices), np.asarray(mesh.faces), f"{path} (trimesh)"
        except ImportError:
            pass
        try:
            import meshio

            mesh = meshio.read(path)
            tris = [c.data for c in mesh.cells if c.type == "triangle"]
            if not tris:
                raise SystemExit(f"{path}: meshio found no triangles")
            return mesh.points[:, :3], np.concatenate(tris), f"{path} (meshio)"
        except ImportError:
            print(f"neither trimesh nor meshio is installed: {path} not read, using a torus")
    return (*torus(1.0, 0.35, 96, 48), "procedural torus")


def torus(major: float, minor: float, n: int, m: int) -> Tuple[np.ndarray, np.ndarray]:
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n, endpoint=False),
                       np.linspace(0, 2 * np.pi, m, endpoint=False), indexing="ij")
    r = major + minor * np.cos(v)
    verts = np.stack([r * np.cos(u), r * np.sin(u), minor * np.sin(v)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    a, b = i * m + j, i * m + (j + 1) % m
    c, d = ((i + 1) % n) * m + j, ((i + 1) % n) * m + (j + 1) % m
    tris = np.concatenate([np.stack([a, c, b], -1), np.stack([b, c, d], -1)]).reshape(-1, 3)
    return verts.astype(np.float32), tris.astype(np.uint32)


def sphere(radius: float, n: int = 16) -> Tuple[np.ndarray, np.ndarray]:
    v, t = torus(0.0, 1.0, n, n)  # a torus of major radius 0 covers the sphere
    return (v * radius).astype(np.float32), t


def normalized(vertices: np.ndarray) -> np.ndarray:
    """Centred at the origin, largest extent 2."""
    v = np.asarray(vertices, np.float64)
    lo, hi = v.min(0), v.max(0)
    return ((v - (lo + hi) / 2) * (2.0 / max((hi - lo).max(), 1e-12))).astype(np.float32)


def wave(vertices: np.ndarray, t: float) -> np.ndarray:
    """A travelling wave along z, in proportion to the distance from the z axis."""
    v = vertices.astype(np.float64)
    rho = np.hypot(v[:, 0], v[:, 1])
    out = v.copy()
    out[:, 2] += 0.15 * rho * np.sin(3.0 * np.arctan2(v[:, 1], v[:, 0]) + 4.0 * t)
    return out.astype(np.float32)


def rotation_z(angle: float, translation=(0.0, 0.0, 0.0)) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0, translation[0]], [s, c, 0, translation[1]],
                     [0, 0, 1, translation[2]]], np.float32)


def camera_rays(width: int, height: int, eye, target, fov_deg: float) -> np.ndarray:
    """(height, width, 6) rays [origin, unit direction] of a pinhole camera."""
    eye, target = np.asarray(eye, np.float64), np.asarray(target, np.float64)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    half = np.tan(np.radians(fov_deg) / 2)
    x = (np.arange(width) + 0.5) / width * 2 - 1
    y = 1 - (np.arange(height) + 0.5) / height * 2
    px, py = np.meshgrid(x * half * width / height, y * half)
    d = forward + px[..., None] * right + py[..., None] * up
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    rays = np.empty((height, width, 6), np.float32)
    rays[..., 0:3] = eye
    rays[..., 3:6] = d
    return rays


def save_depth(path: Path, depth: np.ndarray, frame: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(depth.shape[1] / 80, depth.shape[0] / 80), dpi=80)
    image = ax.imshow(np.ma.masked_invalid(depth), cmap="viridis")
    fig.colorbar(image, ax=ax, label="depth")
    ax.set_title(f"frame {frame}")
    ax.set_axis_off()
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)


def spawn(server_exe: str) -> Tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([server_exe, "--listen", "127.0.0.1:0", "--log-level", "error"],
                            stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    m = re.match(r"listening on (\S+:\d+)", line)
    if not m:
        proc.kill()
        raise SystemExit(f"{server_exe} did not start: {line!r}")
    return proc, m.group(1)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("mesh", nargs="?", help="mesh file (read with trimesh or meshio)")
    p.add_argument("--server", default="127.0.0.1:7878", help="HOST:PORT of pathkd-server")
    p.add_argument("--spawn-server", metavar="EXE", help="start this pathkd-server on a free port")
    p.add_argument("--frames", type=int, default=8)
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--out", default="depth", help="folder for depth_NNNN.png")
    p.add_argument("--save-npy", action="store_true", help="also write depth_NNNN.npy")
    args = p.parse_args(argv)

    vertices, triangles, source = load_mesh(args.mesh)
    vertices = normalized(vertices)
    moon_v, moon_t = sphere(0.2)
    rays = camera_rays(args.width, args.height, eye=(0.0, -3.2, 2.0), target=(0, 0, 0), fov_deg=45)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    proc = None
    address = args.server
    if args.spawn_server:
        proc, address = spawn(args.spawn_server)
    try:
        with pathkd.connect(address) as client:
            print(f"{source}: {len(triangles)} triangles; server {client.welcome.server_version} "
                  f"on {client.welcome.device}")
            scene = client.create_scene([
                (vertices, triangles),
                (moon_v, moon_t, rotation_z(0.0, (1.6, 0.0, 0.3))),
            ])
            t0 = time.perf_counter()
            in_flight: collections.deque = collections.deque()

            def finish(k: int, built, hits_future) -> None:
                hits = hits_future.result(120)  # frame k's hits; frame k+1 is on its way
                depth = hits["t_hit"]  # unit directions: t is the distance
                save_depth(out / f"depth_{k:04d}.png", depth, hits.frame)
                if args.save_npy:
                    np.save(out / f"depth_{k:04d}.npy", depth)
                print(f"frame {hits.frame}: build {built.result().build_ms:.1f} ms, "
                      f"{np.isfinite(depth).mean():.0%} of {depth.size} rays hit, "
                      f"{(hits['geometry_ids'] == 1).sum()} on the moon")

            for k in range(1, args.frames + 1):
                t = k / 8.0
                moon = (1.6 * np.cos(2 * t), 1.6 * np.sin(2 * t), 0.3)
                built = scene.update_async(
                    positions={0: wave(vertices, t)},  # deformation: all of mesh 0's positions
                    transforms={0: rotation_z(0.3 * t),  # a rigid spin of the same mesh
                                1: rotation_z(-2.0 * t, moon)},  # mesh 1 only moves
                )
                in_flight.append((k, built, scene.cast_rays_async(rays)))
                if len(in_flight) == 2:  # two frames in flight
                    finish(*in_flight.popleft())
            while in_flight:
                finish(*in_flight.popleft())
            elapsed = time.perf_counter() - t0
            print(f"{args.frames} frames in {elapsed:.2f} s; images in {out}/")
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(30)
    return 0


if __name__ == "__main__":
    sys.exit(main())
