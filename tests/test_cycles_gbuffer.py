"""Cycles G-buffers read by gpgpu_fx.scenes.cycles: the camera JSON reproduces the pixel
grid (an independent check of the world-to-view transform and the focal length), depth is
the view z, background is masked, AO is Cycles' 1 = open; the committed renders and the
ceiling table agree with each other."""

from __future__ import annotations

import importlib.util
import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest

from gpgpu_fx.errors import ChannelError, ImageIOError
from gpgpu_fx.scenes import cycles

from .conftest import ROOT

RENDERS = ROOT / "benchmarks" / "data" / "cycles"
CEILINGS = ROOT / "benchmarks" / "data" / "ceilings.json"


def _files(shared_dir) -> list:
    return cycles.find(shared_dir, RENDERS)


@pytest.fixture(scope="module")
def blender_dir(shared_data):
    return shared_data / "blender"


def _check_geometry(g: cycles.CyclesGBuffer) -> None:
    h, w = g.shape
    m = g.mask
    assert m.mean() > 0.5
    v = g.view_position()[m].astype(np.float64)
    yy, xx = np.mgrid[0:h, 0:w]
    f = g.focal_px
    # foreground positions project to their own pixel's centre (all but the edge pixels,
    # where the pixel filter mixes two surfaces' positions), within what rounding the
    # world positions to the file's precision moves them: per axis |x| 2^-11 (half) or
    # 2^-24 (float), at most sqrt(3) times that in view space, f (1 + tan) / z in pixels
    ulp = 2.0 ** (-11 if g.camera.get("half") else -24)
    tan = max(w, h) / 2 / f
    tol = 0.01 + f * (1 + tan) * math.sqrt(3) * ulp * np.abs(g.position[m]).max(-1) / v[:, 2]
    ex = np.abs(v[:, 0] / v[:, 2] * f + w / 2 - (xx[m] + 0.5))
    ey = np.abs(v[:, 1] / v[:, 2] * f + h / 2 - (yy[m] + 0.5))
    assert np.mean(ex <= tol) > 0.99 and np.mean(ey <= tol) > 0.99
    assert max(ex.max(), ey.max()) < 0.5
    # planar depth is the view z
    assert np.abs(v[:, 2] - g.depth[m]).max() < 2e-3 * g.depth[m].max()
    n = g.view_normal()[m]
    ln = np.linalg.norm(n, axis=-1)
    assert np.median(np.abs(ln - 1)) < 2e-3  # unit (filtered edge pixels are shorter)
    # normals face the camera: n . (eye - p) > 0 (view space: the eye is the origin)
    assert np.mean((n * v).sum(-1) < 0) > 0.98
    assert np.all((g.ao >= 0) & (g.ao <= 1))
    assert np.all(g.ao[~m] == 1) and np.all(np.isinf(g.depth[~m]))
    assert g.ao_distance > 0 and 0 < g.fov_y < g.fov_x < 120


def test_shared_files_load(blender_dir):
    files = cycles.find(blender_dir)
    assert len(files) >= 4
    for p in files:
        _check_geometry(cycles.load(p))


def test_sky_is_background(blender_dir):
    p = blender_dir / "validation_stairs.exr"
    if not p.is_file():
        pytest.skip("validation_stairs.exr not present")
    g = cycles.load(p)
    assert 0.02 < (~g.mask).mean() < 0.5  # sky at the top of the frame
    assert (~g.mask)[0].mean() > 0.9


def test_committed_renders_load_and_are_half():
    files = cycles.find(RENDERS)
    if not files:
        pytest.skip("no committed Cycles renders in benchmarks/data/cycles")
    import OpenImageIO as oiio

    scenes = set()
    for p in files:
        g = cycles.load(p)
        _check_geometry(g)
        assert g.camera["spp"] >= 256 and g.camera["half"] is True
        scenes.add(g.camera["scene"])
        inp = oiio.ImageInput.open(str(p))
        parts = []
        while inp.seek_subimage(len(parts), 0):
            parts.append((inp.spec().getattribute("name"), str(inp.spec().format)))
        inp.close()
        assert [n for n, _ in parts] == ["ViewLayer.Combined", *cycles.PARTS]
        assert all(fmt == "half" for _, fmt in parts)
    assert len(scenes) >= 5
    assert sum(p.stat().st_size for p in files) <= 10e6


def test_ceilings_cover_every_scene_at_256_rays_full_resolution(blender_dir):
    table = cycles.ceilings(CEILINGS)
    if not table:
        pytest.skip("benchmarks/data/ceilings.json not present")
    for p in _files(blender_dir):
        g = cycles.load(p)
        row = table[g.name]
        assert row["rays"] == 256 and row["resolution"] == [g.shape[1], g.shape[0]]
        assert row["ao_distance"] == g.ao_distance
        best = max(v["correlation"] for v in row["thickness"].values())
        assert row["correlation"] == best and 0.5 < best <= 1.0


def test_missing_json_and_part(tmp_path, blender_dir):
    src = blender_dir / "shared_gbuffer.exr"
    if not src.is_file():
        pytest.skip("shared_gbuffer.exr not present")
    lone = tmp_path / "lone.exr"
    shutil.copy(src, lone)
    with pytest.raises(ImageIOError, match="camera JSON missing"):
        cycles.load(lone)
    # a file without the G-buffer parts: the error names the file's parts
    from gpgpu_fx.io import write_image

    bare = tmp_path / "bare.exr"
    write_image(bare, np.zeros((4, 4, 3), np.float32))
    bare.with_suffix(".json").write_text(json.dumps({"ao_distance": 1.0}))
    with pytest.raises(ChannelError):
        cycles.load(bare)


def test_render_script_without_bpy_is_one_line(tmp_path):
    if importlib.util.find_spec("bpy") is not None:
        pytest.skip("bpy is installed: the script would render")
    script = ROOT / "benchmarks" / "cycles_scenes.py"
    r = subprocess.run([sys.executable, str(script), "--scenes", "rings", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0
    assert "bpy" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    r = subprocess.run([sys.executable, str(script), "--list"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and "floaters" in r.stdout and "plaza" in r.stdout
