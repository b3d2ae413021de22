"""``gpgpu-fx demo``: the whole toolkit on a scene it generates itself, with a report.

It renders an analytic G-buffer and its aliased beauty, writes them as a Blender-style
multi-part EXR, runs the shipped sample pipeline (SSAO, composite, MLAA) on that file,
traces ground-truth AO for comparison, makes cellular and noise textures and a moving
noise strip, computes bounds, runs the quick benchmarks for the charts, and writes
``report.md`` with every image. Nothing is downloaded.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ._paths import sample
from .io import Image, ImageMeta, atomic_write_text, read_image, write_image, write_parts

WIDTH, HEIGHT = 640, 360
FOV_Y = 40.0
RAY_LEN = 1.0  # AO distance of the ground truth, world units (as the pipeline's radius)
ALBEDO = np.array([[0.75, 0.72, 0.66],   # floor
                   [0.85, 0.25, 0.15],   # sphere
                   [0.20, 0.45, 0.80],   # box
                   [0.30, 0.70, 0.35],   # turned box
                   [0.80, 0.78, 0.74]],  # back wall
                  np.float32)


@dataclass
class DemoResult:
    """What the demo made: the report and the figures it quotes."""

    out_dir: Path
    report: Path
    images: dict[str, Path] = field(default_factory=dict)
    figures: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0


def display(x: np.ndarray) -> np.ndarray:
    """Scene-linear to 8-bit display (clip to 0..1, gamma 2.2)."""
    return (np.clip(np.nan_to_num(x), 0.0, 1.0) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8)


SEQUENCE = 4  # frames of a short camera move, for `gpgpu-fx batch`


def _scene(frame: int = 0):
    from .scenes import gbuffer as gb

    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    objs = [gb.FLOOR,
            (gb.SPHERE, dict(center=(-1.3, 0.7, 0.2), radius=0.7)),
            (gb.BOX, dict(center=(0.5, 0.5, 0.6), half=(0.5, 0.5, 0.5))),
            (gb.BOX, dict(center=(1.7, 0.3, -0.5), half=(0.45, 0.3, 0.3),
                          axes=[(c, 0, s), (0, 1, 0), (-s, 0, c)])),
            (gb.PLANE, dict(point=(0, 0, 1.8), normal=(0, 0, -1)))]
    cam = gb.Camera((1.5 - 0.2 * frame, 2.4, -5.5), (0.2, 0.5, 0.5), FOV_Y)
    return gb.render("demo", objs, cam, WIDTH, HEIGHT), cam


def _beauty(sc, cam) -> np.ndarray:
    """Lambert shading of the scene's albedos, one sample per pixel (aliased)."""
    rm, _ = cam.world_to_view()
    light_world = np.array([-0.4, 0.8, -0.45])
    light = rm @ (light_world / np.linalg.norm(light_world))  # into view space
    lam = np.clip(np.einsum("hwc,c->hw", sc.normal, light), 0, None)
    rgb = ALBEDO[np.clip(sc.prim_id, 0, len(ALBEDO) - 1)] * (0.3 + 0.9 * lam)[..., None]
    rgb[sc.prim_id < 0] = (0.55, 0.65, 0.85)  # sky
    alpha = np.ones(sc.prim_id.shape + (1,), np.float32)
    return np.concatenate([rgb, alpha], axis=2).astype(np.float32)


def _gbuffer_parts(sc, cam, beauty: np.ndarray) -> list[Image]:
    """Blender's layout: world-space P and N, planar depth, the beauty."""
    rm, _ = cam.world_to_view()
    n_world = (sc.normal.reshape(-1, 3) @ rm).reshape(sc.normal.shape).astype(np.float32)
    depth = np.where(np.isfinite(sc.depth), sc.depth, 0.0).astype(np.float32)  # 0 = sky
    pos = np.nan_to_num(sc.world_position, nan=0.0).astype(np.float32)

    def part(name: str, arr: np.ndarray, chans: list[str]) -> Image:
        return Image(arr, ImageMeta(channels=[f"{name}.{c}" for c in chans], part=name))

    return [part("ViewLayer.Combined", beauty, list("RGBA")),
            part("ViewLayer.Depth", depth, ["Z"]),
            part("ViewLayer.Position", pos, list("XYZ")),
            part("ViewLayer.Normal", n_world, list("XYZ"))]


def _crop_pair(before: np.ndarray, after: np.ndarray, y: int, x: int, size: int = 48,
               zoom: int = 5) -> np.ndarray:
    """Side-by-side nearest-neighbour zoom of the same crop before and after."""
    a = before[y:y + size, x:x + size]
    b = after[y:y + size, x:x + size]
    gap = np.full((size, 2) + a.shape[2:], 255, a.dtype)
    pair = np.concatenate([a, gap, b], axis=1)
    return pair.repeat(zoom, 0).repeat(zoom, 1)


def run_demo(out_dir: str | Path = "gpgpu-fx-demo", bench: bool = True,
             progress: Callable[[str], None] | None = None) -> DemoResult:
    """Make every demo image and ``report.md`` in ``out_dir``.

    Parameters
    ----------
    out_dir
        Folder to write (created).
    bench
        Also run the quick benchmarks and draw their charts into ``out_dir/charts``.
    progress
        Called with a short label as each step starts.
    """
    from . import bench as benchmod
    from .effects.bounds import bounds
    from .effects.cellular import cellular
    from .effects.mlaa import mlaa
    from .effects.noise import DynamicNoise, perlin
    from .pipeline import Pipeline
    from .quality import correlation, rmse
    from .scenes.gbuffer import trace_ao

    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = DemoResult(out, out / "report.md")
    step = progress or (lambda label: None)

    def save(key: str, name: str, arr: np.ndarray) -> None:
        write_image(out / name, arr)
        res.images[key] = out / name

    step("rendering the G-buffer")
    sc, cam = _scene()
    beauty = _beauty(sc, cam)
    gbuf = out / "gbuffer.exr"
    write_parts(gbuf, _gbuffer_parts(sc, cam, beauty))
    res.images["gbuffer"] = gbuf
    b8 = display(beauty[..., :3])  # what a viewer shows; MLAA runs on it below
    save("beauty", "beauty_aliased.png", b8)
    for k in range(1, SEQUENCE + 1):  # a camera move the batch runner can chew on
        sk, ck = _scene(k)
        write_parts(out / "seq" / f"gbuffer.{k:04d}.exr", _gbuffer_parts(sk, ck, _beauty(sk, ck)))
    res.images["sequence"] = out / "seq" / "gbuffer.#.exr"

    step("running the SSAO + composite + MLAA pipeline")
    pipe = Pipeline.from_toml(sample("pipelines", "ssao_composite_mlaa.toml"))
    pipe.set(f"ao.fov_y={FOV_Y}")
    pipe.set(f"ao.radius={RAY_LEN}")
    run = pipe.run_files([gbuf], out / "pipeline_out.exr")
    res.images["pipeline_exr"] = out / "pipeline_out.exr"
    final = read_image(out / "pipeline_out.exr", "R,G,B")
    ao = read_image(out / "pipeline_out.exr", "AO")
    save("final", "final.png", display(np.asarray(final)))
    save("ao", "ao.png", (np.clip(ao, 0, 1) * 255 + 0.5).astype(np.uint8))
    res.figures["pipeline_device_ms"] = float(run.stats.device_ms)
    res.figures["pipeline_peak_mib"] = run.stats.peak_bytes / 2**20

    step("tracing ground-truth AO")
    truth = trace_ao(sc, RAY_LEN, spp=64, seed=1)
    save("ao_truth", "ao_raytraced.png", (np.clip(truth, 0, 1) * 255 + 0.5).astype(np.uint8))
    valid = sc.valid
    res.figures["ssao_rmse_vs_raytraced"] = float(rmse(np.asarray(ao)[valid], truth[valid]))
    res.figures["ssao_corr_vs_raytraced"] = float(correlation(np.asarray(ao)[valid], truth[valid]))

    step("MLAA before/after and found edges")
    aa8 = mlaa(b8)
    edges = mlaa(b8, show_edges=True)
    save("mlaa_crop", "mlaa_crop.png", _crop_pair(b8, aa8, 150, 300))
    save("mlaa_edges", "mlaa_edges.png", edges)

    step("cellular and noise textures")
    save("cellular_f1", "cellular_f1.png", (cellular((256, 256), 8, "f1") * 255 + 0.5).astype(np.uint8))
    save("cellular_f2f1", "cellular_f2-f1.png",
         (cellular((256, 256), 8, "f2-f1", metric="manhattan") * 255 + 0.5).astype(np.uint8))
    fbm = perlin((256, 256), 64, octaves=5, tileable=True)
    save("noise", "noise_fbm.png", ((np.clip(fbm, -1, 1) * 0.5 + 0.5) * 255 + 0.5).astype(np.uint8))
    dyn = DynamicNoise((96, 96), 24, seed=3)
    frames = []
    for _ in range(8):
        frames.append(dyn.image())
        dyn.step(2)
    strip = np.concatenate([np.pad(f, ((0, 0), (0, 2)), constant_values=1.0) for f in frames], axis=1)
    save("dynamic", "dynamic_noise_strip.png", ((np.clip(strip, -1, 1) * 0.5 + 0.5) * 255 + 0.5).astype(np.uint8))

    step("bounds of the scene")
    pts = sc.world_position.reshape(-1, 3)
    lo, hi = bounds(pts[np.isfinite(pts).all(axis=1)])
    res.figures.update({f"bounds_lo_{a}": float(v) for a, v in zip("xyz", lo)})
    res.figures.update({f"bounds_hi_{a}": float(v) for a, v in zip("xyz", hi)})

    rows = []
    charts: list[Path] = []
    if bench:
        step("quick benchmarks and charts")
        ctx = benchmod.BenchContext(width=WIDTH, height=HEIGHT, repeat=2, quick=True)
        rows = benchmod.run([], ctx)
        charts = benchmod.chart(rows, ctx, out / "charts")
        benchmod.write_json(rows, ctx, out / "bench_quick.json")

    res.seconds = time.perf_counter() - t0
    step("writing the report")
    _report(res, run, rows, charts)
    return res


def _report(res: DemoResult, run, rows, charts: list[Path]) -> None:
    f = res.figures
    rel = lambda p: Path(p).relative_to(res.out_dir).as_posix()  # noqa: E731
    lines = [
        "# gpgpu_fx demo report",
        "",
        f"Everything here was generated by `gpgpu-fx demo` in {res.seconds:.1f} s on this machine "
        f"({WIDTH}x{HEIGHT} G-buffer of an analytic scene; no input files).",
        "",
        "## G-buffer, SSAO, composite, MLAA",
        "",
        f"The scene was written as a Blender-style multi-part EXR (`{rel(res.images['gbuffer'])}`: "
        "ViewLayer.Combined, .Depth, world-space .Position and .Normal) and run through the shipped "
        "sample pipeline `ssao_composite_mlaa.toml`; its output is "
        f"`{rel(res.images['pipeline_exr'])}` (R, G, B, A and AO). A {SEQUENCE}-frame camera move "
        f"in the same layout is in `{rel(res.images['sequence'])}` for `gpgpu-fx batch`.",
        "",
        "| aliased beauty | after SSAO composite + MLAA |",
        "| --- | --- |",
        f"| ![beauty]({rel(res.images['beauty'])}) | ![final]({rel(res.images['final'])}) |",
        "",
        "| SSAO (16 samples, white = open) | ray-traced AO, 64 spp, same ray length |",
        "| --- | --- |",
        f"| ![ao]({rel(res.images['ao'])}) | ![truth]({rel(res.images['ao_truth'])}) |",
        "",
        f"SSAO against the ray-traced AO on this scene: RMSE {f['ssao_rmse_vs_raytraced']:.3f}, "
        f"correlation {f['ssao_corr_vs_raytraced']:.3f}. Pipeline device time "
        f"{f['pipeline_device_ms']:.1f} ms.",
        "",
        "Per-node statistics of the pipeline run:",
        "",
        "```",
        run.stats.format(),
        "```",
        "",
        "MLAA, a crop before (left) and after (right), 5x zoom; and the edges it found "
        "(green horizontal, blue vertical, red both):",
        "",
        f"![mlaa crop]({rel(res.images['mlaa_crop'])})",
        "",
        f"![edges]({rel(res.images['mlaa_edges'])})",
        "",
        "## Procedural textures",
        "",
        "| cellular F1 (euclidean) | cellular F2-F1 (manhattan) | fBm noise, 5 octaves, tileable |",
        "| --- | --- | --- |",
        f"| ![f1]({rel(res.images['cellular_f1'])}) | ![f2f1]({rel(res.images['cellular_f2f1'])}) "
        f"| ![noise]({rel(res.images['noise'])}) |",
        "",
        "Moving noise, every second time step:",
        "",
        f"![dynamic]({rel(res.images['dynamic'])})",
        "",
        "## Bounds",
        "",
        "World-space bounds of the scene's visible points: "
        f"lo ({f['bounds_lo_x']:.3f}, {f['bounds_lo_y']:.3f}, {f['bounds_lo_z']:.3f}), "
        f"hi ({f['bounds_hi_x']:.3f}, {f['bounds_hi_y']:.3f}, {f['bounds_hi_z']:.3f}).",
        "",
    ]
    if rows:
        lines += ["## Speed against accuracy (quick run)", "",
                  "A quick run on small frames (`gpgpu-fx bench --all --quick`); run "
                  "`gpgpu-fx bench --all --chart DIR --json FILE` for the full figures.", ""]
        for c in charts:
            lines.append(f"![{c.stem}]({rel(c)})")
            lines.append("")
        lines += ["| effect | setting | device ms | end-to-end ms | error | measure |",
                  "| --- | --- | ---: | ---: | ---: | --- |"]
        def fmt(v):
            return "-" if v is None else f"{v:.4g}"

        for r in rows:
            lines.append(f"| {r.effect} | {r.setting}{' (baseline)' if r.baseline else ''} | "
                         f"{fmt(r.device_ms)} | {fmt(r.e2e_ms)} | {fmt(r.error)} | {r.error_name} |")
        lines.append("")
    atomic_write_text(res.report, "\n".join(lines))
