#!/usr/bin/env python3
"""Creates a fresh virtual environment, installs the Python client into it the documented
way (``pip install ./clients/python``, dependencies from the package index), and runs
pytest there against the given pathkd-server and pathkd-trace. Any packaging problem (a
missing dependency, a broken build hook, no flatc) fails the run.

The package is built from a copy of clients/python and proto/pathkd.fbs laid out as in
the repository, so that parallel runs do not share setuptools' in-tree build folders and
the source tree stays clean.

    run_in_venv.py --python PY --venv DIR --repo REPO --server EXE --trace EXE
                   [--system-site-packages] -- PYTEST-ARGS...
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path


def run(cmd, **kwargs) -> None:
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True, **kwargs)


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--python", required=True)
    p.add_argument("--venv", required=True, type=Path)
    p.add_argument("--repo", required=True, type=Path)
    p.add_argument("--server", required=True)
    p.add_argument("--trace", required=True)
    p.add_argument("--system-site-packages", action="store_true")
    p.add_argument("pytest_args", nargs=argparse.REMAINDER)
    args = p.parse_args()
    pytest_args = args.pytest_args[1:] if args.pytest_args[:1] == ["--"] else args.pytest_args

    venv = args.venv.resolve()
    shutil.rmtree(venv, ignore_errors=True)
    venv_cmd = [args.python, "-m", "venv", venv]
    if args.system_site_packages:
        venv_cmd.insert(3, "--system-site-packages")
    try:
        run(venv_cmd)
    except subprocess.CalledProcessError:
        print("creating the virtual environment failed (Debian: python3-venv)", file=sys.stderr)
        return 1
    python = venv / "bin" / "python"

    tree = venv / "source"
    ignore = shutil.ignore_patterns("build", "dist", "*.egg-info", "wire", "__pycache__")
    shutil.copytree(args.repo / "clients" / "python", tree / "clients" / "python", ignore=ignore)
    (tree / "proto").mkdir(parents=True)
    shutil.copy2(args.repo / "proto" / "pathkd.fbs", tree / "proto" / "pathkd.fbs")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PATHKD_SCHEMA")}
    run([python, "-m", "pip", "install", "-q", "./clients/python", "pytest"], cwd=tree, env=env)
    # Imported from the environment's site-packages, with its generated wire code.
    run([python, "-c", "import pathkd, pathkd.wire.Envelope, numpy, flatbuffers; "
         "print('pathkd', pathkd.__version__, 'from', pathkd.__file__, '| numpy', "
         "numpy.__version__, '| flatbuffers', flatbuffers.__version__)"], cwd=venv, env=env)

    env.update(PATHKD_SERVER=args.server, PATHKD_TRACE=args.trace)
    cmd = [python, "-m", "pytest", "-p", "no:cacheprovider", "-rs", *pytest_args]
    print("+", " ".join(str(c) for c in cmd), flush=True)
    return subprocess.run([str(c) for c in cmd], cwd=venv, env=env).returncode


if __name__ == "__main__":
    sys.exit(main())
