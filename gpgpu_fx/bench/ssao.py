"""SSAO benchmark: time against RMSE vs ray-traced AO over samples, back faces, blur,
distance LOD, half resolution and ``quality="auto"``; the numpy reference as the
baseline; failure curves (error near depth edges, at grazing angles).

Timing runs on the analytic box-before-a-wall scene at the context's frame size (device
time of every kernel, inputs already on the device); accuracy is measured on all four
analytic scenes at 480x270 (ray-traced ground truth, 256 rays per pixel, ray length =
radius), where the error does not depend on the frame size but the ray tracer stays
cheap. With the shared Blender G-buffer present, its correlation with Cycles' AO is
added as a note.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._paths import shared_data
from ..effects import ssao as fx
from ..image import DeviceImage
from ..quality import correlation, rmse
from ..reference import ssao as ref
from ..runtime import get_device
from ..scenes import gbuffer
from ..timing import time_host, time_interleaved
from . import BenchContext, BenchRecord, FailureSeries, register_bench

RADIUS = 1.0
BLENDER = shared_data("blender", "shared_gbuffer.exr") or Path("shared_gbuffer.exr.absent")


def _settings(quick: bool) -> list[tuple[str, dict]]:
    s = [(f"{n} samples", dict(samples=n)) for n in ((4, 8, 16, 32) if quick else (4, 8, 12, 16, 24, 32))]
    s += [("16 + back faces", dict(samples=16, back=True)),
          ("16 + blur 2", dict(samples=16, blur=2)),
          ("16, full-res depth only", dict(samples=16, mips=False)),
          ("16 article's sum", dict(samples=16, estimator="article")),
          ("8 article's sum", dict(samples=8, estimator="article")),
          ("16 + LOD", dict(samples=16, lod=True)),
          ("16 half-res", dict(samples=16, half_res=True)),
          ("32 half-res + blur 2", dict(samples=32, half_res=True, blur=2))]
    if not quick:
        s += [("16 + blur 4", dict(samples=16, blur=4)), ("8 + blur 2", dict(samples=8, blur=2)),
              ("16 + back + blur 2", dict(samples=16, back=True, blur=2))]
    return s


def _kw(opts: dict, back) -> dict:
    """``opts`` as ssao keywords: ``back=True`` becomes ``back_position=back``."""
    kw = dict(opts)
    if kw.pop("back", False):
        kw["back_position"] = back
    return kw


def _accuracy(data, opts: dict) -> tuple[float, float]:
    pa, pt = [], []
    for sc, truth in data:
        ao = fx.ssao(sc.position, sc.normal, radius=RADIUS, **_kw(opts, sc.back_position))
        pa.append(ao[sc.valid])
        pt.append(truth[sc.valid])
    a, t = np.concatenate(pa), np.concatenate(pt)
    return rmse(a, t), correlation(a, t)


def timing_frame(w: int, h: int, dev):
    """The timing scene (boxes before a wall) at w x h, with its position, normal and
    back-face buffers on ``dev``."""
    sc = gbuffer.box(w, h)
    return (sc, *(DeviceImage.from_numpy(x, dev) for x in (sc.position, sc.normal, sc.back_position)))


@register_bench("ssao")
def bench_ssao(ctx: BenchContext) -> list[BenchRecord]:
    dev = get_device()
    w, h = (320, 240) if ctx.quick else (ctx.width, ctx.height)
    aw, ah = (160, 90) if ctx.quick else (480, 270)
    spp = 64 if ctx.quick else 256
    data = [(sc, gbuffer.trace_ao(sc, RADIUS, spp=spp, seed=11)) for sc in gbuffer.all_scenes(aw, ah)]
    big, dpos, dnrm, dback = timing_frame(w, h, dev)
    mp = w * h / 1e6
    rows: list[BenchRecord] = []
    repeat = 2 if ctx.quick else max(3, min(ctx.repeat, 5))
    # every setting timed in turn within each repeat, so a busy shared machine slows them
    # alike and their ratios to 16 samples mean something (row by row they swung +-30%)
    settings = _settings(ctx.quick)
    calls = {name: (lambda kw=_kw(opts, dback): fx.ssao(dpos, dnrm, radius=RADIUS, **kw))
             for name, opts in settings}
    calls["auto"] = lambda: fx.ssao(dpos, dnrm, radius=RADIUS, quality="auto", error_budget=0.03)
    on_dev = time_interleaved(calls, repeat=repeat, device=dev)
    from_host = time_interleaved({name: (lambda kw=_kw(opts, big.back_position):
                                         fx.ssao(big.position, big.normal, radius=RADIUS, **kw))
                                  for name, opts in settings}, repeat=max(1, repeat - 1), device=dev)
    for name, opts in settings:
        dev_ms, e2e_ms = on_dev[name][0], from_host[name][0]
        err, cor = _accuracy(data, opts)
        rows.append(BenchRecord("ssao", name, dev_ms, e2e_ms, err, "RMSE vs ray-traced AO",
                                extra=dict(ms_per_mp=round(dev_ms / mp, 2), correlation=round(cor, 4))))
    # quality="auto": the pick for this G-buffer and what it costs (the pick included)
    pick = fx.auto_quality(big.position, big.normal, radius=RADIUS, error_budget=0.03)
    auto_ms = on_dev["auto"][0]  # the probes included
    err, cor = _accuracy(data, dict(samples=pick["samples"], half_res=pick["half_res"], blur=pick["blur"]))
    rows.append(BenchRecord("ssao", "auto (budget 0.03)", auto_ms, None, err, "RMSE vs ray-traced AO",
                            extra=dict(pick={k: pick[k] for k in ("samples", "half_res", "blur")},
                                       estimated_rmse=round(pick["estimated_rmse"], 4),
                                       correlation=round(cor, 4), ms_per_mp=round(auto_ms / mp, 2))))
    # baseline: the numpy reference on a crop, scaled to the frame
    crop = (slice(0, min(h, 270)), slice(0, min(w, 480)))
    cp, cn = np.ascontiguousarray(big.position[crop]), np.ascontiguousarray(big.normal[crop])
    ms, _ = time_host(lambda: ref.ssao(cp, cn, radius=RADIUS), repeat=1, warmup=0)  # the default estimator
    err, cor = _accuracy(data, {})
    rows.append(BenchRecord("ssao", "numpy reference 16", None, ms * (w * h) / cp[..., 0].size, err,
                            "RMSE vs ray-traced AO", baseline=True, extra=dict(scaled_from=list(cp.shape[:2]))))
    # cost against the screen radius: the article's per-pixel random rotation sends the
    # lanes of one SIMD gather to unrelated cache lines, so time grows with the radius
    # unless far samples read a decimated depth level (mips)
    f = (h / 2) / np.tan(np.radians(big.fov_y / 2))
    zmed = float(np.median(big.position[..., 2][big.valid]))
    radii = (0.05, 0.1, 0.25, 0.5, 1.0)
    xs = [round(r * fx.calibrated(16)["radius_mult"] * f / zmed, 1) for r in radii]
    series = {}
    curve = time_interleaved({(r, mips): (lambda r=r, mips=mips: fx.ssao(dpos, dnrm, radius=r, mips=mips))
                              for r in radii for mips in (True, False)}, repeat=repeat, device=dev)
    for label, mips in (("depth levels (default)", True), ("full-res depth only", False)):
        series[f"{w}x{h}, {label}"] = (xs, [curve[(r, mips)][0] / mp for r in radii])
    ctx.failures.append(FailureSeries("ssao", "device time vs screen radius (16 samples)",
                                      "screen radius at the median depth (px)", "ms per megapixel",
                                      series, log_x=True))
    base16 = next(r for r in rows if r.setting == "16 samples")
    for r in rows:
        if r.device_ms is not None:
            r.extra["vs_16"] = round(r.device_ms / base16.device_ms, 3)
    _failures(ctx, data)
    _blender_note(ctx)
    ctx.notes.append(f"ssao: timing scene box-before-wall {w}x{h}, radius {RADIUS}; 16 samples "
                     f"{base16.device_ms:.1f} ms = {base16.device_ms / mp:.1f} ms/MP device time "
                     f"(bar: 40 ms/MP); accuracy on 4 analytic scenes at {aw}x{ah}, {spp} rays/px")
    return rows


def _failures(ctx: BenchContext, data) -> None:
    from scipy.ndimage import distance_transform_edt

    sc, truth = next(d for d in data if d[0].name == "box")
    z = np.where(sc.valid, sc.position[..., 2], 0.0)
    # depth discontinuities: neighbours differing by > 10% of depth
    edge = np.zeros_like(sc.valid)
    for ax in (0, 1):
        d = np.abs(np.diff(z, axis=ax)) > 0.1 * np.maximum(z[:-1] if ax == 0 else z[:, :-1], 1e-6)
        if ax == 0:
            edge[:-1] |= d
            edge[1:] |= d
        else:
            edge[:, :-1] |= d
            edge[:, 1:] |= d
    dist = distance_transform_edt(~edge)
    bins = [0, 2, 4, 8, 16, 32, 64, 1e9]
    series = {}
    for name, opts in (("16", {}), ("16 + blur 2", dict(blur=2)), ("16 half-res", dict(half_res=True)),
                       ("16 + back faces", dict(back=True))):
        ao = fx.ssao(sc.position, sc.normal, radius=RADIUS, **_kw(opts, sc.back_position))
        xs, ys = [], []
        for lo, hi in zip(bins[:-1], bins[1:]):
            m = sc.valid & (dist >= lo) & (dist < hi)
            if m.sum() > 20:
                xs.append(float(lo))
                ys.append(rmse(ao, truth, m))
        series[name] = (xs, ys)
    ctx.failures.append(FailureSeries("ssao", "error near depth edges (box before wall)",
                                      "distance to the nearest depth discontinuity (px, bin start)",
                                      "RMSE vs ray-traced AO", series))
    # grazing angles: error by the angle between the normal and the view ray, all scenes
    series = {}
    for name, opts in (("16", {}), ("32", dict(samples=32)), ("16 + blur 2", dict(blur=2))):
        errs = {}
        for s2, t2 in data:
            ao = fx.ssao(s2.position, s2.normal, radius=RADIUS, **_kw(opts, s2.back_position))
            p = np.where(s2.valid[..., None], s2.position, 1.0)
            v = p / np.linalg.norm(p, axis=-1, keepdims=True)
            ang = np.degrees(np.arccos(np.clip(-(v * s2.normal).sum(-1), -1, 1)))
            for lo in range(0, 90, 10):
                m = s2.valid & (ang >= lo) & (ang < lo + 10)
                if m.any():
                    e = errs.setdefault(lo, [0.0, 0])
                    e[0] += float(((ao[m] - t2[m]) ** 2).sum())
                    e[1] += int(m.sum())
        ks = sorted(k for k, e in errs.items() if e[1] > 50)
        series[name] = ([float(k) for k in ks], [float(np.sqrt(errs[k][0] / errs[k][1])) for k in ks])
    tilts = [0.5, 1, 2, 5, 10, 30, 60, 89]
    flat = [float(fx.ssao(p.position, p.normal, radius=RADIUS).max())
            for p in (gbuffer.flat_plane(160, 120, t) for t in tilts)]
    ctx.failures.append(FailureSeries("ssao", "error at grazing angles",
                                      "angle between normal and view ray (degrees, bin start)",
                                      "RMSE vs ray-traced AO", series))
    ctx.failures.append(FailureSeries("ssao", "flat plane self-occlusion vs view tilt",
                                      "view tilt below the horizon (degrees)", "max occlusion (should be 0)",
                                      {"16 samples": (tilts, flat)}, log_x=True))


def _blender_note(ctx: BenchContext) -> None:
    if not BLENDER.exists():
        ctx.notes.append("ssao: shared Blender G-buffer absent; no Cycles comparison")
        return
    from ..io import read_image

    P = np.asarray(read_image(BLENDER, "ViewLayer.Position"), np.float32)
    N = np.asarray(read_image(BLENDER, "ViewLayer.Normal"), np.float32)
    z = np.asarray(read_image(BLENDER, "ViewLayer.Depth"), np.float32)
    z = z[..., 0] if z.ndim == 3 else z
    cy = 1.0 - np.asarray(read_image(BLENDER, "ViewLayer.Ambient Occlusion"), np.float32)[..., 0]
    m = (z > 0) & (z < 1e9)
    parts = []
    for name, kw in (("16", {}), ("32", dict(samples=32)), ("16+blur2", dict(blur=2)),
                     ("16 article's sum", dict(estimator="article")),
                     ("16 article's sum + blur2", dict(estimator="article", blur=2))):
        ao = fx.ssao(P, N, depth=z, radius=1.0, **kw)
        parts.append(f"{name}: corr {correlation(ao, cy, m):.3f} RMSE {rmse(ao, cy, m):.3f}")
    ctx.notes.append("ssao vs Cycles AO (shared_gbuffer.exr, noise floor ~0.013 RMS): " + "; ".join(parts))
