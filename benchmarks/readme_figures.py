"""Make the pictures the README shows, from real runs of the library.

    python benchmarks/readme_figures.py [docs/images]

Needs ``../shared/data/blender`` for the Cycles comparison (skipped without it). The
charts come from ``gpgpu-fx bench --all --chart docs/charts --json docs/bench.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

import gpgpu_fx
from gpgpu_fx.demo import display
from gpgpu_fx.quality import correlation, edge_psnr, rmse
from gpgpu_fx.scenes import shapes2d

ROOT = Path(__file__).resolve().parents[1]
BLENDER = ROOT.parent / "shared" / "data" / "blender"


def zoom(img: np.ndarray, k: int) -> np.ndarray:
    return img.repeat(k, 0).repeat(k, 1)


def side_by_side(*imgs: np.ndarray, gap: int = 4) -> np.ndarray:
    h = max(i.shape[0] for i in imgs)
    parts = []
    for i, im in enumerate(imgs):
        if im.ndim == 2:
            im = np.repeat(im[..., None], 3, axis=2)
        im = im[..., :3]
        pad = np.full((h - im.shape[0],) + im.shape[1:], 255, im.dtype)
        parts.append(np.concatenate([im, pad], axis=0))
        if i < len(imgs) - 1:
            parts.append(np.full((h, gap, 3), 255, im.dtype))
    return np.concatenate(parts, axis=1)


def noise_figures(out: Path) -> None:
    """docs/images/noise_gallery.png: each lattice type, each fractal and a warped texture
    (top of each pair: gpgpu_fx.noise; below: FastNoise Lite with the same settings);
    noise3d_gallery.png: the same for slices of 3D noise; and the cellular return types."""
    import pyfastnoiselite.pyfastnoiselite as fnl

    from gpgpu_fx.bench.noise import FNL_TYPES, _fnl_settings, _fnl_warped
    from gpgpu_fx.bench import _fnl

    size = 160
    ys, xs = np.mgrid[0:size, 0:size].astype(np.float32) + np.float32(0.5)
    coords = np.stack([xs.ravel(), ys.ravel()])
    peer = _fnl.Peer(coords, 1)
    to8 = lambda a: ((np.clip(a, -1, 1) * 0.5 + 0.5) * 255 + 0.5).astype(np.uint8)  # noqa: E731
    descs = [gpgpu_fx.Noise(type=t, frequency=0.03) for t in FNL_TYPES]
    descs += [gpgpu_fx.Noise(type="opensimplex2", frequency=0.02, fractal=f, octaves=5)
              for f in ("fbm", "ridged", "pingpong")]
    warped = gpgpu_fx.Noise(type="opensimplex2", frequency=0.02, fractal="fbm", octaves=3,
                            warp="progressive", warp_amp=30.0)
    ours, theirs = [], []
    for d in descs + [warped]:
        ours.append(to8(d.image((size, size))))
        gen = _fnl_warped(peer, d) if d.warp != "none" else peer.generator(_fnl_settings(d))
        theirs.append(to8(gen().reshape(size, size)))
    top, bottom = side_by_side(*ours, gap=3), side_by_side(*theirs, gap=3)
    gpgpu_fx.write_image(out / "noise_gallery.png", np.concatenate(
        [top, np.full((3,) + top.shape[1:], 255, np.uint8), bottom], axis=0))
    # 3D: the z = 40 slice of each type's volume, its fBm and a warped fBm, beside FastNoise
    # Lite's 3D noise (rotation None: its default OpenSimplex2 orientation, ours too)
    z = 40.0
    peer3 = _fnl.Peer(np.concatenate([coords, np.full((1, size * size), z, np.float32)]), 1)
    descs3 = [gpgpu_fx.Noise(type=t, frequency=0.03) for t in FNL_TYPES]
    descs3 += [gpgpu_fx.Noise(type="opensimplex2s", frequency=0.02, fractal="fbm", octaves=5),
               gpgpu_fx.Noise(type="perlin", frequency=0.02, fractal="ridged", octaves=5),
               warped]
    ours, theirs = [], []
    for d in descs3:
        ours.append(to8(d.image((1, size, size), offset=(0.0, 0.0, z - 0.5))[0]))
        gen = _fnl_warped(peer3, d) if d.warp != "none" else peer3.generator(
            {**_fnl_settings(d), "rotation_type_3d": "RotationType3D_None"})
        theirs.append(to8(gen().reshape(size, size)))
    top, bottom = side_by_side(*ours, gap=3), side_by_side(*theirs, gap=3)
    gpgpu_fx.write_image(out / "noise3d_gallery.png", np.concatenate(
        [top, np.full((3,) + top.shape[1:], 255, np.uint8), bottom], axis=0))
    cells = [(gpgpu_fx.cellular((size, size), 6, f) * 255 + 0.5).astype(np.uint8)
             for f in ("f1", "f2-f1", "f1+f2", "f1*f2", "f1/f2", "cell")]
    cells.append((np.clip(gpgpu_fx.noise((size, size), type="cellular", frequency=6 / size,
                                          cellular_return="f2-f1", warp="progressive",
                                          warp_amp=12.0, warp_frequency=0.02) / 0.6, 0, 1)
                  * 255 + 0.5).astype(np.uint8))
    gpgpu_fx.write_image(out / "cellular_gallery.png", side_by_side(*cells, gap=3))
    del fnl


def main(out: Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    facts: dict = {}
    house = gpgpu_fx.read_image(ROOT / "samples" / "house.png")
    gpgpu_fx.write_image(out / "house_gray.png", gpgpu_fx.grayscale(house))

    # MLAA on the analytic shapes: aliased | MLAA | 8x8 supersampled truth
    scene = shapes2d.render("composite", shapes2d.composite_scene(128), 128)
    aa = gpgpu_fx.mlaa(scene.aliased)
    crop = (slice(20, 84), slice(30, 94))
    gpgpu_fx.write_image(out / "mlaa_shapes.png", side_by_side(
        zoom(scene.aliased[crop], 4), zoom(aa[crop], 4), zoom(scene.truth[crop], 4)))
    facts["mlaa_edge_psnr_gain_db"] = round(
        edge_psnr(aa, scene.truth, scene.aliased) - edge_psnr(scene.aliased, scene.truth, scene.aliased), 2)
    gpgpu_fx.write_image(out / "mlaa_edges.png", zoom(gpgpu_fx.mlaa(np.asarray(house), show_edges=True), 2))
    gpgpu_fx.write_image(out / "house_mlaa.png", side_by_side(
        zoom(np.asarray(house)[80:150, 40:130], 4), zoom(gpgpu_fx.mlaa(np.asarray(house))[80:150, 40:130], 4)))

    # SSAO on Blender's G-buffer beside Cycles' own ray-traced AO pass
    gb = BLENDER / "shared_gbuffer.exr"
    if gb.is_file():
        cam = json.loads((BLENDER / "shared_gbuffer.json").read_text())
        p = gpgpu_fx.read_image(gb, "ViewLayer.Position")
        n = gpgpu_fx.read_image(gb, "ViewLayer.Normal")
        z = gpgpu_fx.read_image(gb, "ViewLayer.Depth.Z")
        cycles = np.asarray(gpgpu_fx.read_image(gb, "ViewLayer.Ambient Occlusion"))[..., 0]
        radius = float(cam.get("ao_distance", 1.0))
        ao = gpgpu_fx.ssao(p, n, depth=z, radius=radius, blur=0)
        ao_blur = gpgpu_fx.ssao(p, n, depth=z, radius=radius)  # the default, blur 2
        valid = np.isfinite(np.asarray(z)) & (np.asarray(z) > 0) & (np.asarray(z) < 1e9)
        facts["blender_ssao_corr"] = round(correlation(ao[valid], cycles[valid]), 3)
        facts["blender_ssao_rmse"] = round(rmse(ao[valid], cycles[valid]), 3)
        facts["blender_ssao_blur2_corr"] = round(correlation(ao_blur[valid], cycles[valid]), 3)
        facts["blender_ssao_blur2_rmse"] = round(rmse(ao_blur[valid], cycles[valid]), 3)
        to8 = lambda a: (np.clip(a, 0, 1) * 255 + 0.5).astype(np.uint8)  # noqa: E731 (AO: white = open)
        beauty = display(np.asarray(gpgpu_fx.read_image(gb, "ViewLayer.Combined"))[..., :3])
        gpgpu_fx.write_image(out / "blender_ao.jpg", side_by_side(beauty, to8(ao_blur), to8(cycles)))

    # procedural textures
    tex = [
        (gpgpu_fx.cellular((192, 192), 6, "f1") * 255 + 0.5).astype(np.uint8),
        (gpgpu_fx.cellular((192, 192), 6, "f2-f1") * 255 + 0.5).astype(np.uint8),
        (gpgpu_fx.cellular((192, 192), 6, "f1", metric="manhattan") * 255 + 0.5).astype(np.uint8),
        ((np.clip(gpgpu_fx.perlin((192, 192), 48, octaves=5, tileable=True), -1, 1) * 0.5 + 0.5) * 255
         + 0.5).astype(np.uint8),
    ]
    gpgpu_fx.write_image(out / "textures.png", side_by_side(*tex))
    dyn = gpgpu_fx.DynamicNoise((96, 96), 24, seed=3)
    frames = []
    for _ in range(6):
        frames.append(((np.clip(dyn.image(), -1, 1) * 0.5 + 0.5) * 255 + 0.5).astype(np.uint8))
        dyn.step(3)
    gpgpu_fx.write_image(out / "dynamic_noise.png", side_by_side(*frames, gap=2))
    noise_figures(out)
    # the demo's scene: aliased beauty, pipeline result, SSAO and ray-traced AO
    import shutil
    import tempfile

    from gpgpu_fx.demo import run_demo

    with tempfile.TemporaryDirectory() as tmp:
        res = run_demo(tmp, bench=False)
        for key in ("beauty", "final", "ao", "ao_truth"):
            shutil.copy(res.images[key], out / f"demo_{key}.png")
        facts.update({k: round(v, 3) for k, v in res.figures.items() if k.startswith("ssao")})
    (out / "facts.json").write_text(json.dumps(facts, indent=1))
    return facts


if __name__ == "__main__":
    print(main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "images"))
