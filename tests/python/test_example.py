"""clients/python/examples/animated_depth.py runs against a server and writes images.

It needs matplotlib: CTest runs this file in a virtual environment over Debian's
python3-matplotlib (the python.example test); elsewhere it skips when matplotlib is
missing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scenes import uv_sphere, write_obj

EXAMPLE = Path(__file__).resolve().parents[2] / "clients/python/examples/animated_depth.py"


def run_example(server, out: Path, *extra: str) -> str:
    proc = subprocess.run(
        [sys.executable, str(EXAMPLE), "--server", server.address, "--frames", "3",
         "--width", "64", "--height", "48", "--out", str(out), "--save-npy", *extra],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


def test_example_writes_an_animated_depth_image_per_frame(server, tmp_path):
    pytest.importorskip("matplotlib", reason="the example saves images with matplotlib")
    output = run_example(server, tmp_path)
    assert "procedural torus" in output
    depths = []
    for k in (1, 2, 3):
        png = (tmp_path / f"depth_{k:04d}.png").read_bytes()
        assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 1000
        depth = np.load(tmp_path / f"depth_{k:04d}.npy")
        assert depth.shape == (48, 64) and depth.dtype == np.float32
        hit = np.isfinite(depth)
        assert 0.05 < hit.mean() < 0.95
        assert (depth[hit] > 1.0).all() and (depth[hit] < 6.0).all()  # the camera is 3.8 away
        depths.append(depth)
        assert f"frame {k}:" in output
    assert not np.array_equal(depths[0], depths[2]), "the mesh moves between frames"


def test_example_reads_a_mesh_file(server, tmp_path):
    pytest.importorskip("matplotlib", reason="the example saves images with matplotlib")
    mesh = tmp_path / "sphere.obj"
    write_obj(mesh, *uv_sphere(1.0, (0, 0, 0), 12, 16))
    output = run_example(server, tmp_path / "out", str(mesh))
    readers = []
    for name in ("trimesh", "meshio"):
        try:
            __import__(name)
            readers.append(name)
        except ImportError:
            pass
    if readers:
        assert f"{mesh} ({readers[0]})" in output and "384 triangles" in output
    else:
        assert "neither trimesh nor meshio is installed" in output
    assert (tmp_path / "out" / "depth_0003.png").is_file()
