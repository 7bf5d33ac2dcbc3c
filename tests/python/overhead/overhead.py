#!/usr/bin/env python3
"""The Python client's overhead over the C++ client: the same server, scene and rays.

Starts pathkd-server on a free loopback port, writes a 65,536-triangle sphere and a
batch of camera rays (1024 x 1024 by default), then alternates pathkd-client-timing (the
C++ client library: Connection::trace, blocking) and this package's Scene.cast_rays on
the same rays, each on its own connection and scene, and prints the median call times.
Two batches: rays that hit the sphere (the engine's trace dominates) and the same rays
reversed so that they all miss (the engine does almost nothing: what remains is the cost
of the clients and the socket). Run it in an environment where pathkd is installed:

    cmake --build build --target pathkd-server pathkd-client-timing
    python overhead.py --server build/server/pathkd-server \\
        --cpp build/tests/python/pathkd-client-timing --runs 5
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from scenes import uv_sphere  # noqa: E402

import pathkd  # noqa: E402


def camera_rays(side: int) -> np.ndarray:
    """(side*side, 8) rays of a camera at z = 3 looking at the unit sphere."""
    x = (np.arange(side) + 0.5) / side * 2 - 1
    px, py = np.meshgrid(x * 0.36, x * 0.36)
    rays = np.zeros((side * side, 8), np.float32)
    rays[:, 2] = 3.0
    d = np.stack([px.ravel(), py.ravel(), -np.ones(side * side)], 1)
    rays[:, 4:7] = d / np.linalg.norm(d, axis=1, keepdims=True)
    rays[:, 7] = np.inf
    return rays


def start_server(exe: str):
    proc = subprocess.Popen([exe, "--listen", "127.0.0.1:0", "--log-level", "error"],
                            stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    if not line.startswith("listening on "):
        proc.kill()
        raise SystemExit(f"server did not start: {line!r}")
    return proc, line.split()[-1]


def python_times(address: str, vertices, triangles, rays, repeats: int):
    with pathkd.connect(address, timeout=None) as client:
        with client.create_scene([(vertices, triangles)]) as scene:
            scene.cast_rays(rays)  # warm-up
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                result = scene.cast_rays(rays)
                times.append((time.perf_counter() - t0) * 1000)
                assert result["t_hit"].shape == (len(rays),)
            return times, int(np.isfinite(result["t_hit"]).sum())


def cpp_times(exe: str, address: str, files, repeats: int):
    out = subprocess.run([exe, address, *files, str(repeats)], capture_output=True, text=True,
                         check=True)
    return [float(x) for x in out.stdout.split()]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--server", required=True, help="pathkd-server executable")
    p.add_argument("--cpp", required=True, help="pathkd-client-timing executable")
    p.add_argument("--side", type=int, default=1024, help="rays: side x side")
    p.add_argument("--runs", type=int, default=5, help="alternating runs of each client")
    p.add_argument("--repeats", type=int, default=2, help="timed calls per run")
    p.add_argument("--miss-repeats", type=int, default=5, help="timed calls per run, misses")
    args = p.parse_args()

    vertices, triangles = uv_sphere(1.0, (0, 0, 0), 128, 256)  # 65,536 triangles
    hit_rays = camera_rays(args.side)
    miss_rays = hit_rays.copy()
    miss_rays[:, 4:7] *= -1
    proc, address = start_server(args.server)
    print(f"server {address}; {len(triangles)} triangles; {len(hit_rays)} rays; "
          f"pathkd {pathkd.__version__}, numpy {np.__version__}")
    try:
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            vertices.tofile(tmp / "positions.f32")
            triangles.astype("<u4").tofile(tmp / "indices.u32")
            rows = []
            for name, rays, repeats in (("camera (hit)", hit_rays, args.repeats),
                                        ("reversed (miss)", miss_rays, args.miss_repeats)):
                rays.tofile(tmp / "rays.bin")
                files = [tmp / "positions.f32", tmp / "indices.u32", tmp / "rays.bin"]
                six = np.concatenate([rays[:, 0:3], rays[:, 4:7]], axis=1)
                times = {"C++": [], "Python (R,8)": [], "Python (R,6)": []}
                hits = 0
                for run in range(args.runs):
                    order = list(times)
                    if run % 2:
                        order.reverse()  # alternate who goes first
                    for who in order:
                        if who == "C++":
                            t = cpp_times(args.cpp, address, [str(f) for f in files], repeats)
                        else:
                            batch = rays if who == "Python (R,8)" else six
                            t, hits = python_times(address, vertices, triangles, batch, repeats)
                        times[who] += t
                for who, t in times.items():
                    print(f"{name}, {who}: {[round(x) for x in t]} ms")
                rows.append((name, hits, times))
            print()
            print("| batch | rays hit | client | calls | median | over the C++ client |")
            print("|---|---|---|---|---|---|")
            for name, hits, times in rows:
                mc = statistics.median(times["C++"])
                for who, t in times.items():
                    m = statistics.median(t)
                    extra = "" if who == "C++" else f"{m - mc:+.1f} ms ({(m / mc - 1) * 100:+.1f} %)"
                    print(f"| {name} | {hits:,} | {who} | {len(t)} | {m:.1f} ms | {extra} |")
    finally:
        proc.terminate()
        proc.wait(30)
    return 0


if __name__ == "__main__":
    sys.exit(main())
