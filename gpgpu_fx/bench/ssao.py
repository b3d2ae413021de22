"""SSAO benchmark: time against error on scenes the calibration did not see, over sample
counts, blur, half resolution, back faces and ``quality="auto"``; the numpy reference as
the baseline; failure curves (error against the ray length, near depth edges, at grazing
angles; self-occlusion of a flat plane; cost against the screen radius).

Timing runs on the analytic box-before-a-wall scene at the context's frame size (device
time of every kernel, inputs already on the device), the settings timed in turn. Error is
measured on the calibration's unseen part (:func:`gpgpu_fx.calibrate.unseen_part`: the
random analytic validation scenes and the sphere on a plane, plus every unseen Cycles
G-buffer found), pooled RMSE over all their pixels against ray-traced AO or Cycles' AO
pass; the quick run uses a smaller unseen set. The Cycles scenes' correlation and its gap
to the screen-space ceiling are added as extras, the shared Blender scene as a note.
"""

from __future__ import annotations

import numpy as np

from .. import calibrate
from ..effects import ssao as fx
from ..image import DeviceImage
from ..quality import correlation, rmse
from ..reference import ssao as ref
from ..runtime import get_device
from ..scenes import gbuffer, random_scenes
from ..timing import time_host, time_interleaved
from . import BenchContext, BenchRecord, FailureSeries, register_bench

RADIUS = 1.0
DEFAULT = "16 samples, blur 2 (default)"


def _settings(quick: bool) -> list[tuple[str, dict]]:
    s = [(f"{n} samples, blur 2" if n != 16 else DEFAULT, dict(samples=n))
         for n in ((4, 8, 16, 32) if quick else (4, 8, 12, 16, 24, 32))]
    s += [("16 samples, no blur", dict(samples=16, blur=0)),
          ("16 samples, blur 4", dict(samples=16, blur=4)),
          ("8 samples, blur 4", dict(samples=8, blur=4)),
          ("16 half-res, blur 2", dict(samples=16, half_res=True)),
          ("32 half-res, blur 2", dict(samples=32, half_res=True))]
    if not quick:
        s += [("8 half-res, blur 2", dict(samples=8, half_res=True)),
              ("24 half-res, blur 4", dict(samples=24, half_res=True, blur=4))]
    return s


def _kw(opts: dict, back) -> dict:
    """``opts`` as ssao keywords: ``back=True`` becomes ``back_position=back``."""
    kw = dict(opts)
    if kw.pop("back", False):
        kw["back_position"] = back
    return kw


def timing_frame(w: int, h: int, dev):
    """The timing scene (boxes before a wall) at w x h, with its position, normal and
    back-face buffers on ``dev``."""
    sc = gbuffer.box(w, h)
    return (sc, *(DeviceImage.from_numpy(x, dev) for x in (sc.position, sc.normal, sc.back_position)))


def unseen_cases(quick: bool) -> list[calibrate.Case]:
    """The calibration's unseen part (the quick run: one scene of each random kind at low
    ray counts, the sphere on a plane, the Cycles scenes)."""
    if not quick:
        return calibrate.unseen_part()
    cs = random_scenes.cases("validation", per_kind=1, spp=64)
    cs += [random_scenes.sphere_on_plane_case(width=160, height=120, spp=64)]
    return [calibrate._analytic(c) for c in cs] + calibrate.cycles_cases()[1]


def accuracy(cases: list[calibrate.Case], opts: dict) -> dict:
    """Pooled RMSE and correlation over every case's pixels; per Cycles case its
    correlation and gap to the ceiling."""
    pa, pt, gaps, cyc = [], [], [], {}
    for c in cases:
        kw = _kw(opts, None)
        if "back_position" in kw:  # a back-face buffer exists for the analytic scenes only
            if c.kind != "analytic":
                continue
            kw["back_position"] = _back(c)
        ao = np.asarray(fx.ssao(c.position, c.normal, depth=c.depth, radius=c.radius, **kw))
        pa.append(ao[c.mask])
        pt.append(c.truth[c.mask])
        if c.kind == "cycles":
            cor = correlation(ao, c.truth, c.mask)
            cyc[c.name] = round(cor, 4)
            if c.ceiling is not None:
                gaps.append(c.ceiling - cor)
    a, t = np.concatenate(pa), np.concatenate(pt)
    out = dict(rmse=rmse(a, t), correlation=correlation(a, t), cycles=cyc)
    if gaps:
        out.update(max_gap=round(max(gaps), 4), median_gap=round(float(np.median(gaps)), 4))
    return out


_BACK: dict[str, np.ndarray] = {}


def _back(c: calibrate.Case) -> np.ndarray:
    """The back-face buffer of an analytic case (rendered again: the case keeps only the
    front buffers)."""
    if c.name not in _BACK:
        if c.name.startswith("sphere_on_plane"):
            sc = gbuffer.sphere_on_plane(c.position.shape[1], c.position.shape[0])
        else:
            split, rest = c.name.split("/")
            kind, idx = rest.rsplit("-", 1)
            lay = random_scenes.layout(kind, int(idx), split=split)
            sc = gbuffer.render(lay.name, list(lay.objects), lay.camera, c.position.shape[1],
                                c.position.shape[0])
        _BACK[c.name] = sc.back_position
    return _BACK[c.name]


@register_bench("ssao")
def bench_ssao(ctx: BenchContext) -> list[BenchRecord]:
    dev = get_device()
    w, h = (320, 240) if ctx.quick else (ctx.width, ctx.height)
    cases = unseen_cases(ctx.quick)
    big, dpos, dnrm, dback = timing_frame(w, h, dev)
    mp = w * h / 1e6
    rows: list[BenchRecord] = []
    repeat = 2 if ctx.quick else max(3, min(ctx.repeat, 5))
    # every setting timed in turn within each repeat, so a busy shared machine slows them
    # alike and their ratios to the default mean something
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
        acc = accuracy(cases, opts)
        rows.append(BenchRecord("ssao", name, dev_ms, e2e_ms, acc["rmse"], "RMSE, unseen scenes",
                                extra=dict(ms_per_mp=round(dev_ms / mp, 2),
                                           correlation=round(acc["correlation"], 4),
                                           **{k: acc[k] for k in ("max_gap", "median_gap") if k in acc},
                                           cycles=acc["cycles"])))
    # quality="auto": the pick for this G-buffer and what it costs (the pick included)
    pick = fx.auto_quality(big.position, big.normal, radius=RADIUS, error_budget=0.03)
    acc = accuracy(cases, {k: pick[k] for k in ("samples", "half_res", "blur")})
    auto_ms = on_dev["auto"][0]
    rows.append(BenchRecord("ssao", "auto (budget 0.03)", auto_ms, None, acc["rmse"], "RMSE, unseen scenes",
                            extra=dict(pick={k: pick[k] for k in ("samples", "half_res", "blur")},
                                       estimated_rmse=round(pick["estimated_rmse"], 4),
                                       correlation=round(acc["correlation"], 4),
                                       ms_per_mp=round(auto_ms / mp, 2))))
    # baseline: the numpy reference on a crop, scaled to the frame
    crop = (slice(0, min(h, 135)), slice(0, min(w, 240)))
    cp, cn = np.ascontiguousarray(big.position[crop]), np.ascontiguousarray(big.normal[crop])
    prm = {k: v for k, v in vars(fx.tuning(16)).items() if k in ref.PARAMS}
    ms, _ = time_host(lambda: ref.ssao(cp, cn, radius=RADIUS, blur_radius=2, params=prm), repeat=1, warmup=0)
    base = next(r for r in rows if r.setting == DEFAULT)
    rows.append(BenchRecord("ssao", "numpy reference 16", None, ms * (w * h) / cp[..., 0].size, base.error,
                            "RMSE, unseen scenes", baseline=True, extra=dict(scaled_from=list(cp.shape[:2]))))
    for r in rows:
        if r.device_ms is not None:
            r.extra["vs_default"] = round(r.device_ms / base.device_ms, 3)
    _back_note(ctx, cases, dpos, dnrm, dback, mp, repeat)
    _cost_curve(ctx, dpos, dnrm, w, h, big, repeat)
    _failures(ctx, cases)
    _blender_note(ctx)
    ctx.notes.append(f"ssao: timing scene box-before-wall {w}x{h}, radius {RADIUS}; default "
                     f"{base.device_ms:.1f} ms = {base.device_ms / mp:.1f} ms/MP device time (bar: "
                     f"16 samples at 1920x1080 <= 40 ms/MP); error on {len(cases)} unseen scenes")
    return rows


def _back_note(ctx: BenchContext, cases, dpos, dnrm, dback, mp: float, repeat: int) -> None:
    """The back-face buffer (exact thickness) exists for the analytic scenes only, so its
    error is not comparable with the chart's: a note beside the same scenes without it."""
    an = [c for c in cases if c.random]
    with_back, without = accuracy(an, dict(back=True)), accuracy(an, {})
    t = time_interleaved({"back": lambda: fx.ssao(dpos, dnrm, radius=RADIUS, back_position=dback),
                          "front": lambda: fx.ssao(dpos, dnrm, radius=RADIUS)}, repeat=repeat)
    ctx.notes.append(f"ssao: back-face buffer (exact thickness), unseen random analytic scenes only: RMSE "
                     f"{with_back['rmse']:.4f} against {without['rmse']:.4f} without, "
                     f"{t['back'][0] / mp:.1f} against {t['front'][0] / mp:.1f} ms/MP")


def _cost_curve(ctx: BenchContext, dpos, dnrm, w: int, h: int, big, repeat: int) -> None:
    """Device time against the screen radius, with and without the depth levels."""
    dev = get_device()
    mp = w * h / 1e6
    f = (h / 2) / np.tan(np.radians(big.fov_y / 2))
    zmed = float(np.median(big.position[..., 2][big.valid]))
    radii = (0.05, 0.1, 0.25, 0.5, 1.0)
    tun = fx.tuning(16)
    xs = [round(r * tun.radius_mult * f / zmed, 1) for r in radii]
    curve = time_interleaved({(r, m): (lambda r=r, m=m: fx.ssao_tuned(dpos, dnrm, tun.replace(mips=m),
                                                                        radius=r, blur=0))
                              for r in radii for m in (True, False)}, repeat=repeat, device=dev)
    series = {f"{w}x{h}, {label}": (xs, [curve[(r, m)][0] / mp for r in radii])
              for label, m in (("depth levels (default)", True), ("full-res depth only", False))}
    ctx.failures.append(FailureSeries("ssao", "device time vs screen radius (16 samples, no blur)",
                                      "screen radius at the median depth (px)", "ms per megapixel",
                                      series, log_x=True))


def _failures(ctx: BenchContext, cases: list[calibrate.Case]) -> None:
    from scipy.ndimage import distance_transform_edt

    an = [c for c in cases if c.random]
    memo: dict = {}

    def run(c, **opts):  # deterministic: each setting once per scene, shared by the curves
        key = (c.name, tuple(sorted(opts.items())))
        if key not in memo:
            memo[key] = fx.ssao(c.position, c.normal, radius=c.radius, **opts)
        return memo[key]

    # the ray length: error against ray length / object size (radius handling)
    pts = {}
    for name, opts in (("16, blur 2", {}), ("32, blur 2", dict(samples=32))):
        xs, ys = [], []
        for c in an:
            lay = random_scenes.layout(c.name.split("/")[1].rsplit("-", 1)[0],
                                       int(c.name.rsplit("-", 1)[1]), split=c.name.split("/")[0])
            ao = run(c, **opts)
            xs.append(round(lay.ray_ratio, 3))
            ys.append(rmse(ao, c.truth, c.mask))
        order = np.argsort(xs)
        pts[name] = ([xs[i] for i in order], [ys[i] for i in order])
    ctx.failures.append(FailureSeries("ssao", "error vs ray length (unseen random scenes)",
                                      "ray length / object size", "RMSE vs ray-traced AO", pts, log_x=True))
    # depth discontinuities: error by distance to the nearest one, pooled over the scenes
    bins = [0, 2, 4, 8, 16, 32, 1e9]
    series = {}
    for name, opts in (("16, blur 2", {}), ("16, no blur", dict(blur=0)), ("16 half-res", dict(half_res=True))):
        acc = {lo: [0.0, 0] for lo in bins[:-1]}
        for c in an:
            z = np.where(c.mask, c.position[..., 2], 0.0)
            edge = np.zeros_like(c.mask)
            for ax in (0, 1):
                d = np.abs(np.diff(z, axis=ax)) > 0.1 * np.maximum(z[:-1] if ax == 0 else z[:, :-1], 1e-6)
                if ax == 0:
                    edge[:-1] |= d
                    edge[1:] |= d
                else:
                    edge[:, :-1] |= d
                    edge[:, 1:] |= d
            dist = distance_transform_edt(~edge)
            ao = run(c, **opts)
            for lo, hi in zip(bins[:-1], bins[1:]):
                m = c.mask & (dist >= lo) & (dist < hi)
                acc[lo][0] += float(((ao[m] - c.truth[m]) ** 2).sum())
                acc[lo][1] += int(m.sum())
        ks = [lo for lo in bins[:-1] if acc[lo][1] > 50]
        series[name] = ([float(k) for k in ks], [float(np.sqrt(acc[k][0] / acc[k][1])) for k in ks])
    ctx.failures.append(FailureSeries("ssao", "error near depth edges (unseen random scenes)",
                                      "distance to the nearest depth discontinuity (px, bin start)",
                                      "RMSE vs ray-traced AO", series))
    # grazing angles: error by the angle between the normal and the view ray
    series = {}
    for name, opts in (("16, blur 2", {}), ("32, blur 2", dict(samples=32))):
        errs = {}
        for c in an:
            ao = run(c, **opts)
            p = np.where(c.mask[..., None], c.position, 1.0)
            v = p / np.linalg.norm(p, axis=-1, keepdims=True)
            ang = np.degrees(np.arccos(np.clip(-(v * c.normal).sum(-1), -1, 1)))
            for lo in range(0, 90, 10):
                m = c.mask & (ang >= lo) & (ang < lo + 10)
                if m.any():
                    e = errs.setdefault(lo, [0.0, 0])
                    e[0] += float(((ao[m] - c.truth[m]) ** 2).sum())
                    e[1] += int(m.sum())
        ks = sorted(k for k, e in errs.items() if e[1] > 50)
        series[name] = ([float(k) for k in ks], [float(np.sqrt(errs[k][0] / errs[k][1])) for k in ks])
    ctx.failures.append(FailureSeries("ssao", "error at grazing angles (unseen random scenes)",
                                      "angle between normal and view ray (degrees, bin start)",
                                      "RMSE vs ray-traced AO", series))
    tilts = [0.5, 1, 2, 5, 10, 30, 60, 89]
    flat = [float(1 - fx.ssao(p.position, p.normal, radius=RADIUS).min())
            for p in (gbuffer.flat_plane(160, 120, t) for t in tilts)]
    ctx.failures.append(FailureSeries("ssao", "flat plane self-occlusion vs view tilt",
                                      "view tilt below the horizon (degrees)",
                                      "max darkening, 1 - min AO (should be 0)",
                                      {"16 samples": (tilts, flat)}, log_x=True))


def _blender_note(ctx: BenchContext) -> None:
    shared = calibrate.cycles_cases()[2]
    if not shared:
        ctx.notes.append("ssao: shared Blender G-buffer absent; no Cycles comparison")
        return
    c = shared[0]
    parts = []
    for name, kw in (("16, blur 2 (default)", {}), ("16, no blur", dict(blur=0)), ("32", dict(samples=32))):
        ao = fx.ssao(c.position, c.normal, depth=c.depth, radius=c.radius, **kw)
        parts.append(f"{name}: corr {correlation(ao, c.truth, c.mask):.3f} RMSE {rmse(ao, c.truth, c.mask):.3f}")
    ctx.notes.append("ssao vs Cycles AO (shared_gbuffer.exr, noise floor ~0.013 RMS): " + "; ".join(parts))
