"""Shared fixtures: the shared data folder beside the repository (skipped when absent).

The suite tests the *installed* package: CI copies ``tests/`` out of the checkout and runs it
there (``.ci/run``), so nothing here may import the source tree or count on the current
directory. ``ROOT`` is the checkout, for the files a test reads from it (the README, the
samples as a user sees them in a clone, ``../shared/data``): ``GPGPU_FX_CHECKOUT`` when set,
else the folder above this one. The CLI runs as the installed ``gpgpu-fx`` command does, in a
scratch directory.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

try:
    import gpgpu_fx.clkernels  # noqa: F401 - installed inside the package, never beside it
except ModuleNotFoundError:
    import gpgpu_fx

    pytest.exit(f"gpgpu_fx was imported from {Path(gpgpu_fx.__file__).parent} without its kernels: "
                "install it (pip install -e '.[test]') and run the suite as `python -P -m pytest -q`, "
                "so the checkout is not on sys.path", returncode=4)

ROOT = Path(os.environ.get("GPGPU_FX_CHECKOUT") or Path(__file__).resolve().parents[1]).resolve()
SHARED_DATA = ROOT.parent / "shared" / "data"
if SHARED_DATA.is_dir():
    # the benchmarks (and the commands that run them) find the shared data through this
    os.environ.setdefault("GPGPU_FX_SHARED_DATA", str(SHARED_DATA))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data`` beside the repository root; tests using it skip without it."""
    if not SHARED_DATA.is_dir():
        pytest.skip("../shared/data is not present (a user's clone lacks it)")
    return SHARED_DATA


@pytest.fixture(scope="session")
def exr_images(shared_data: Path) -> Path:
    p = shared_data / "openexr-images"
    if not p.is_dir():
        pytest.skip("openexr-images not present")
    return p


@pytest.fixture(scope="session")
def blender_gbuffer(shared_data: Path) -> Path:
    p = shared_data / "blender" / "shared_gbuffer.exr"
    if not p.is_file():
        pytest.skip("blender G-buffer not present")
    return p


def cli_argv() -> list[str]:
    """The installed ``gpgpu-fx`` console script of this interpreter's environment."""
    script = Path(sys.executable).parent / "gpgpu-fx"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "gpgpu_fx.cli.main"]


def cli_env(env: dict | None = None) -> dict:
    """The environment a CLI subprocess gets: this one, without GPGPU_FX_DEBUG."""
    e = dict(os.environ)
    e.pop("GPGPU_FX_DEBUG", None)
    e.update(env or {})
    return e


def run_cli(*args: str, cwd: Path | None = None, env: dict | None = None, timeout: float = 300):
    """Run the gpgpu-fx command in a subprocess; returns CompletedProcess (text).

    It runs in a fresh scratch directory unless ``cwd`` is given, so it can never pick up
    the source tree from the current directory.
    """
    if cwd is None:
        cwd = Path(tempfile.mkdtemp(prefix="gpgpu-fx-cli-"))
    return subprocess.run(cli_argv() + list(args), cwd=cwd, env=cli_env(env),
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def downloads(monkeypatch):
    """Count every device-to-host transfer (copies into host arrays, maps, to_numpy)."""
    import numpy as np
    import pyopencl as cl

    from gpgpu_fx.image import DeviceImage

    moved: list = []
    real_copy, real_map, real_dl = cl.enqueue_copy, cl.enqueue_map_buffer, DeviceImage.to_numpy

    def copy(queue, dest, src, **k):
        if isinstance(dest, np.ndarray):
            moved.append(("copy", dest.nbytes))
        return real_copy(queue, dest, src, **k)

    monkeypatch.setattr(cl, "enqueue_copy", copy)
    monkeypatch.setattr(cl, "enqueue_map_buffer", lambda *a, **k: moved.append(("map",)) or real_map(*a, **k))
    monkeypatch.setattr(DeviceImage, "to_numpy", lambda self: moved.append(("to_numpy",)) or real_dl(self))
    return moved
