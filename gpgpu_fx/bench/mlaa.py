"""MLAA benchmark: quality against 8x8-supersampled ground truth and device time.

The headline is measured on the 33 shared cases beside SMAA 1x (``../shared/data/mlaa``,
its outputs and ``smaa.json``; ``GPGPU_FX_SHARED_DATA`` names another folder): the edge-PSNR
gain over no antialiasing pooled over all edge pixels, the mean of per-case gains, the
worst case, a per-category table and the damage on the already-exact rectangle; the same
figures on the held-out :func:`~gpgpu_fx.scenes.shapes2d.validation` set (no SMAA output
there: against the article's algorithm, a 3x3 Gaussian blur and no AA). Then the knobs,
on the analytic shapes set (:mod:`gpgpu_fx.scenes.shapes2d`):
PSNR, edge PSNR (pixels where truth and aliased differ) and SSIM, and the edge-PSNR gain
over no antialiasing, both as the mean of per-shape gains and pooled over all edge
pixels of the set. Speed is device time on one aliased frame of the requested size (and
720p / 1080p rows for the issue's bars), plus a flat and a noise frame (the cheapest and
the most expensive case). Failure curves: MLAA on noise, on sub-pixel lines, under a
sub-pixel pan, per wedge angle, and on already soft input (with and without the
stitching refinement).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from .. import quality
from ..effects.mlaa import mlaa
from ..image import DeviceImage
from ..reference import mlaa as ref
from ..runtime import get_device
from ..scenes import shapes2d
from ..timing import time_call, time_host
from . import BenchContext, BenchRecord, FailureSeries, register_bench

DEFAULT = {"threshold": 16, "edges": "color", "max_search": 64, "refine": True, "vertical": "transpose",
           "mode": "fit"}
GAIN = "pooled edge-PSNR gain (dB)"


def _settings(quick: bool) -> list[tuple[str, dict]]:
    """One knob at a time from the default."""
    s = [("default (fit t16 color s64 refine)", {}), ("mode article", {"mode": "article"})]
    for t in ((8, 32) if quick else (4, 8, 32, 64)):
        s.append((f"threshold {t}", {"threshold": t}))
    for e in ("luma", "depth"):
        s.append((f"edges {e}", {"edges": e}))
    for m in ((4, 16) if quick else (2, 4, 8, 16, 32)):
        s.append((f"max_search {m}", {"max_search": m}))
    s.append(("refine off", {"refine": False}))
    # the article's transposing optimisation against the same code walking columns
    s.append(("vertical pass direct (no transpose)", {"vertical": "direct"}))
    return s


def _depth_of(img: np.ndarray) -> np.ndarray:
    # the shape at depth 1 in front of a background at depth 2: the same silhouette
    return np.where(img[..., 0] == img[0, 0, 0], 2.0, 1.0).astype(np.float32)


def _gain(out: np.ndarray, sc) -> float:
    """Edge-PSNR gain of ``out`` over the aliased input of scene ``sc`` (dB)."""
    return quality.edge_psnr(out, sc.truth, sc.aliased) - quality.edge_psnr(sc.aliased, sc.truth, sc.aliased)


def quality_of(scenes, **kw) -> dict:
    """Mean PSNR / edge PSNR / SSIM over ``scenes`` and the edge-PSNR gains over no AA."""
    ps, eps, ss, gains, err_aa, err_none = [], [], [], [], [], []
    for sc in scenes:
        args = dict(DEFAULT, **kw)
        if args["edges"] == "depth":
            args["depth"] = _depth_of(sc.aliased)
        out = mlaa(sc.aliased, **args)
        m = quality.edge_mask(sc.truth, sc.aliased)
        ps.append(quality.psnr(out, sc.truth))
        e_out = quality.edge_psnr(out, sc.truth, sc.aliased)
        eps.append(e_out)
        gains.append(e_out - quality.edge_psnr(sc.aliased, sc.truth, sc.aliased))
        ss.append(quality.ssim(out, sc.truth))
        err_aa.append(quality.mse(out, sc.truth, m) * m.sum())
        err_none.append(quality.mse(sc.aliased, sc.truth, m) * m.sum())
    out = {
        "psnr": float(np.mean(ps)), "edge_psnr": float(np.mean(eps)), "ssim": float(np.mean(ss)),
        "edge_gain_mean_db": float(np.mean(gains)),
        "edge_gain_pooled_db": float(10 * np.log10(sum(err_none) / max(sum(err_aa), 1e-12))),
    }
    for k in dict.fromkeys(s.kind for s in scenes):
        out[f"gain_{k}_db"] = float(np.mean([g for g, s in zip(gains, scenes) if s.kind == k]))
    return {k: round(v, 3) for k, v in out.items()}


def shared_dir() -> Path | None:
    """The shared SMAA comparison data (``shared_data("mlaa")``: ``GPGPU_FX_SHARED_DATA`` or
    ../shared/data), None when absent or without its ``smaa.json``."""
    from .._paths import shared_data

    d = shared_data("mlaa")
    return d if d is not None and (d / "smaa.json").is_file() else None


def shared_cases(d: Path) -> list[dict]:
    """The shared cases: smaa.json's entries with ``aliased`` and ``truth`` arrays."""
    from ..io import read_image

    cases = json.loads((d / "smaa.json").read_text())["cases"]
    for c in cases:
        c["aliased"] = np.ascontiguousarray(read_image(d / f"{c['file']}.aliased.png"))
        c["truth"] = np.ascontiguousarray(read_image(d / f"{c['file']}.truth.png"))
    return cases


def score(cases: list[dict], outs: list[np.ndarray]) -> dict:
    """Pooled and mean edge-PSNR gain, the worst case, per-kind means and the damage on
    already-exact cases (RMSE, LSB) of ``outs`` against the cases' truth."""
    e_none = e_out = 0.0
    gains, kinds, damage = {}, {}, []
    for c, out in zip(cases, outs):
        al, gt = c["aliased"], c["truth"]
        m = quality.edge_mask(gt, al)
        if not m.any():
            damage.append(quality.rmse(np.asarray(out)[..., :3], gt[..., :3]))
            continue
        g = quality.edge_psnr(out, gt, al) - quality.edge_psnr(al, gt, al)
        gains[c["name"]] = g
        kinds.setdefault(c["kind"], []).append(g)
        e_out += quality.mse(out, gt, m) * m.sum()
        e_none += quality.mse(al, gt, m) * m.sum()
    worst = min(gains, key=gains.get)
    return {"pooled_gain_db": round(float(10 * np.log10(e_none / max(e_out, 1e-12))), 3),
            "mean_gain_db": round(float(np.mean(list(gains.values()))), 3),
            "worst_case": worst, "worst_gain_db": round(float(gains[worst]), 3),
            "per_kind_db": {k: round(float(np.mean(v)), 3) for k, v in kinds.items()},
            "damage_lsb": round(float(np.mean(damage)), 3) if damage else None}


def smaa_score(cases: list[dict], preset: str) -> dict:
    """The same figures for SMAA 1x from smaa.json (``preset``: low or high)."""
    e_none = sum(c["no_aa_sq_err"] for c in cases if c["edge_pixels"])
    e_out = sum(c[f"smaa_{preset}_sq_err"] for c in cases if c["edge_pixels"])
    gains = {c["name"]: c[f"smaa_{preset}_edge_psnr_gain_db"] for c in cases if c["edge_pixels"]}
    kinds: dict = {}
    for c in cases:
        if c["edge_pixels"]:
            kinds.setdefault(c["kind"], []).append(gains[c["name"]])
    worst = min(gains, key=gains.get)
    dmg = [c[f"smaa_{preset}_rmse_lsb_vs_truth"] for c in cases if not c["edge_pixels"]]
    return {"pooled_gain_db": round(float(10 * np.log10(e_none / e_out)), 3),
            "mean_gain_db": round(float(np.mean(list(gains.values()))), 3),
            "worst_case": worst, "worst_gain_db": round(float(gains[worst]), 3),
            "per_kind_db": {k: round(float(np.mean(v)), 3) for k, v in kinds.items()},
            "damage_lsb": round(float(np.mean(dmg)), 3) if dmg else None}


def _validation_cases() -> list[dict]:
    return [{"name": s.name, "kind": s.kind, "aliased": s.aliased, "truth": s.truth} for s in shapes2d.validation(96)]


def _blur(img: np.ndarray, cv2) -> np.ndarray:
    return cv2.GaussianBlur(img, (3, 3), 0)


def _table_note(title: str, scores: dict[str, dict]) -> str:
    """A per-category table (one line per method) for the bench's notes."""
    kinds = list(dict.fromkeys(k for sc in scores.values() for k in sc["per_kind_db"]))
    head = f"{title}\n  {'method':28s} {'pooled':>7s} {'mean':>7s} {'worst (case)':>34s} {'damage':>7s} " + \
        " ".join(f"{k:>8s}" for k in kinds)
    lines = [head]
    for name, sc in scores.items():
        dmg = "-" if sc["damage_lsb"] is None else f"{sc['damage_lsb']:.2f}"
        worst = f"{sc['worst_gain_db']:+.2f} ({sc['worst_case']})"
        lines.append(f"  {name:28s} {sc['pooled_gain_db']:+7.2f} {sc['mean_gain_db']:+7.2f} {worst:>34s} {dmg:>7s} "
                     + " ".join(f"{sc['per_kind_db'].get(k, float('nan')):+8.2f}" for k in kinds))
    return "\n".join(lines)


def _frame(w: int, h: int) -> np.ndarray:
    """An aliased RGBA8 frame of analytic shapes (the composite scene, tiled)."""
    tile = min(w, h)
    cov = shapes2d.rasterize(shapes2d.composite_scene(tile), tile, tile, 1)
    reps = (-(-h // tile), -(-w // tile))
    return np.ascontiguousarray(shapes2d.colorize(np.tile(cov, reps)[:h, :w]))


def _time(img: np.ndarray, ctx: BenchContext, **kw) -> tuple[float, float]:
    dev = get_device()
    d = DeviceImage.from_numpy(img, dev)
    args = dict(DEFAULT, **kw)
    if args["edges"] == "depth":
        args["depth"] = DeviceImage.from_numpy(_depth_of(img), dev)
    dev_ms, _, _ = time_call(lambda: mlaa(d, **args), repeat=ctx.repeat, device=dev)
    e2e_ms, _, _ = time_call(lambda: mlaa(img, **args), repeat=max(3, ctx.repeat // 2), device=dev)
    return dev_ms, e2e_ms


def _cpu_ms(img: np.ndarray, repeat: int, **kw) -> float:
    """Best process CPU time of one call on a device-resident ``img`` (all threads: PoCL's
    workers run the kernels), which other processes on a shared machine do not inflate."""
    dev = get_device()
    d = DeviceImage.from_numpy(img, dev)
    best = float("inf")
    for _ in range(repeat):
        dev.finish()
        t0 = time.process_time()
        mlaa(d, **dict(DEFAULT, **kw))
        dev.finish()
        best = min(best, (time.process_time() - t0) * 1e3)
    return best


def noise_frames(w: int, h: int) -> dict[str, np.ndarray]:
    """RGBA8 frames where edges are everywhere and no staircase is coherent: uniform noise,
    and a horizontal ramp with Gaussian grain of sigma 6 LSB (per channel, as sensor noise
    or a path tracer's leaves it, and the same in all channels)."""
    rng = np.random.default_rng(1)
    ramp = np.linspace(0, 255, w)[None, :, None]
    alpha = np.full((h, w, 1), 255.0)
    colour = np.clip(ramp + rng.normal(0, 6, (h, w, 3)), 0, 255)
    mono = np.clip(ramp + rng.normal(0, 6, (h, w, 1)), 0, 255)
    return {"uniform noise": rng.integers(0, 256, (h, w, 4), dtype=np.uint8),
            "grain sigma 6": np.concatenate([colour, alpha], axis=2).astype(np.uint8),
            "grey grain sigma 6": np.concatenate([mono] * 3 + [alpha], axis=2).astype(np.uint8)}


def _speed_rows(ctx: BenchContext, rows: list[BenchRecord], img: np.ndarray, content: str | None = None,
                rounds: int = 3) -> dict[str, tuple[float, float, float]]:
    """Modes fit and article timed in turn on ``img`` (``rounds`` rounds, best of each: the
    issue's bar is fit within 1.5x of article in the same run); appends a row per mode with
    the ratios to article in ``extra`` and returns mode -> (device, end-to-end, CPU ms)."""
    h, w = img.shape[:2]
    best: dict[str, list[float]] = {}
    for _ in range(rounds):
        for m in ("article", "fit"):
            t = (*_time(img, ctx, mode=m), _cpu_ms(img, ctx.repeat, mode=m))
            best[m] = [min(a, b) for a, b in zip(best.get(m, t), t)]
    err = {"fit": rows[0].error, "article": rows[1].error}
    for m in ("fit", "article"):
        extra = {"size": [w, h], "ratio_to_article": round(best[m][0] / best["article"][0], 3),
                 "cpu_ms": round(best[m][2], 3), "cpu_ratio_to_article": round(best[m][2] / best["article"][2], 3)}
        if content:
            extra["content"] = content
        rows.append(BenchRecord("mlaa", f"{m} {content + ' ' if content else ''}@{w}x{h}", best[m][0], best[m][1],
                                None if content else err[m], GAIN, extra=extra, higher_is_better=True))
    return {m: tuple(v) for m, v in best.items()}


def pan_changes(scene, size: int = 64, steps: int = 9, **kw) -> dict[str, dict[str, float]]:
    """Frame-to-frame change on edge pixels under a 1/8-pixel pan (1/16 vertically), for
    no AA (``none``), MLAA and the ground truth: ``mean``/``rms`` of the change and
    ``error``/``rms_error`` of the change minus the ground truth's (the flicker seen)."""
    fr: dict[str, list] = {"none": [], "mlaa": [], "truth": []}
    masks = []
    for k in range(steps):
        off = (k / 8.0, k / 16.0)
        al = shapes2d.colorize(shapes2d.rasterize(scene, size, size, 1, off))
        gt = shapes2d.colorize(shapes2d.rasterize(scene, size, size, 8, off))
        fr["none"].append(al[..., :3].astype(np.float64))
        fr["mlaa"].append(mlaa(al, **kw)[..., :3].astype(np.float64))
        fr["truth"].append(gt[..., :3].astype(np.float64))
        masks.append(quality.edge_mask(gt, al))
    g = fr["truth"]
    out = {}
    for name, f in fr.items():
        sel = [masks[k] | masks[k + 1] for k in range(steps - 1)]
        d = [(f[k + 1] - f[k])[sel[k]] for k in range(steps - 1)]
        e = [((f[k + 1] - f[k]) - (g[k + 1] - g[k]))[sel[k]] for k in range(steps - 1)]
        out[name] = {"mean": float(np.mean([np.abs(x).mean() for x in d])),
                     "rms": float(np.mean([np.sqrt((x ** 2).mean()) for x in d])),
                     "error": float(np.mean([np.abs(x).mean() for x in e])),
                     "rms_error": float(np.mean([np.sqrt((x ** 2).mean()) for x in e])),
                     "per_step_rms_error": [float(np.sqrt((x ** 2).mean())) for x in e]}
    return out


def _value_noise(h: int, w: int, cell: int, seed: int) -> np.ndarray:
    from scipy.ndimage import zoom

    g = np.random.default_rng(seed).random((h // cell + 2, w // cell + 2))
    return np.clip(zoom(g, cell, order=3)[:h, :w], 0, 1)


def _failures(ctx: BenchContext, size: int) -> None:
    # 1. noise: how much MLAA changes a noise texture it should leave alone
    amps = [8, 16, 32, 64, 128, 255]
    series = {}
    for t in (8, 16, 32):
        ys = []
        for a in amps:
            n = _value_noise(size, size, 3, 7) * a + (128 - a / 2)
            img = np.dstack([n, n, n, np.full_like(n, 255)]).astype(np.uint8)
            ys.append(float(np.abs(mlaa(img, threshold=t).astype(float) - img)[..., :3].mean()))
        series[f"threshold {t}"] = (amps, ys)
    ctx.failures.append(FailureSeries("mlaa", "MLAA on a noise texture (cell 3 px): change it makes",
                                      "noise amplitude (0-255)", "mean |change| (LSB)", series))
    # 2. sub-pixel lines: what MLAA can and cannot recover
    widths = [0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0]
    c = size / 2 + 0.137
    series = {}
    for ang in (7.0, 30.0):
        ys = []
        for wd in widths:
            sc = shapes2d.render("l", shapes2d.line(wd, ang, c, c, 0.8 * size), size)
            ys.append(_gain(mlaa(sc.aliased), sc))
        series[f"line at {ang:g} deg"] = (widths, ys)
    ys = []
    for wd in widths:  # isolated dots of that diameter on a grid of 25 phases
        dots = [shapes2d.disc(wd / 2, 8 + 16 * i + 0.2 * (i % 5), 8 + 16 * j + 0.2 * (j % 5))
                for i in range(size // 16) for j in range(size // 16)]
        sc = shapes2d.render("d", lambda x, y: np.any([d(x, y) for d in dots], axis=0), size)
        ys.append(_gain(mlaa(sc.aliased), sc))
    series["dots (diameter)"] = (widths, ys)
    ctx.failures.append(FailureSeries("mlaa", "sub-pixel lines and dots: edge-PSNR gain over no AA",
                                      "line width or dot diameter (px)", "edge PSNR gain (dB)", series))
    # 3. wedge angle
    angles = list(shapes2d.WEDGE_ANGLES)
    ys = []
    for a in angles:
        sc = shapes2d.render("w", shapes2d.half_plane(a, c, c + 0.29), size)
        ys.append(_gain(mlaa(sc.aliased), sc))
    ctx.failures.append(FailureSeries("mlaa", "edge-PSNR gain per half-plane angle", "angle (deg)",
                                      "edge PSNR gain (dB)", {"MLAA default": (angles, ys)}))
    # 4. sub-pixel pan
    r = pan_changes(shapes2d.composite_scene(64))
    steps = list(range(1, 9))
    ctx.failures.append(FailureSeries(
        "mlaa", "1/8-pixel pan: flicker (change minus the ground truth's change) on edges",
        "pan step (1/8 px each)", "RMS error of the frame-to-frame change (LSB)",
        {"no AA": (steps, r["none"]["per_step_rms_error"]), "MLAA": (steps, r["mlaa"]["per_step_rms_error"])}))
    ctx.notes.append(
        "mlaa pan (composite scene, 1/8 px steps), edge pixels: mean |change| no-AA "
        f"{r['none']['mean']:.2f}, MLAA {r['mlaa']['mean']:.2f}, truth {r['truth']['mean']:.2f} LSB; "
        f"RMS change {r['none']['rms']:.1f} / {r['mlaa']['rms']:.1f} / {r['truth']['rms']:.1f}; "
        f"|change - truth's| {r['none']['error']:.2f} / {r['mlaa']['error']:.2f}")
    # 5. already soft input: MLAA degrades it, the refinement less
    sss = [1, 2, 3, 4]
    series = {"input": ([], []), "MLAA refine off": ([], []), "MLAA refine on": ([], [])}
    ins = [shapes2d.half_plane(a, c, c + 0.29) for a in (5.0, 18.0, 35.0, 63.0)] + \
          [shapes2d.disc(r_, c, c - 0.071) for r_ in (6.5, 25.0)]
    for s in sss:
        vals = {k: [] for k in series}
        for f in ins:
            inp = shapes2d.colorize(shapes2d.rasterize(f, size, size, s))
            gt = shapes2d.colorize(shapes2d.rasterize(f, size, size, 8))
            vals["input"].append(quality.psnr(inp, gt))
            vals["MLAA refine off"].append(quality.psnr(mlaa(inp, refine=False), gt))
            vals["MLAA refine on"].append(quality.psnr(mlaa(inp, refine=True), gt))
        for k in series:
            series[k][0].append(s)
            series[k][1].append(float(np.mean(vals[k])))
    ctx.failures.append(FailureSeries("mlaa", "input already antialiased (s x s supersampled)",
                                      "input samples per pixel axis", "PSNR vs 8x8 truth (dB)", series))
    cv2 = ctx.peer("cv2")
    if cv2 is not None:
        # 6. already antialiased text: how much MLAA alters it, with and without refinement
        txt = np.full((64, 200, 3), 235, np.uint8)
        cv2.putText(txt, "MLAA aa text 0123", (4, 40), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (20, 20, 20), 1, cv2.LINE_AA)
        ch = {r: float(np.abs(mlaa(txt, refine=r).astype(float) - txt).mean()) for r in (False, True)}
        ctx.notes.append(f"mlaa on antialiased text (OpenCV LINE_AA): mean |change| {ch[False]:.2f} LSB "
                         f"with refinement off, {ch[True]:.2f} on")


def _none_quality(scenes) -> dict:
    return {"psnr": round(float(np.mean([quality.psnr(s.aliased, s.truth) for s in scenes])), 3),
            "edge_psnr": round(float(np.mean([quality.edge_psnr(s.aliased, s.truth, s.aliased) for s in scenes])), 3),
            "ssim": round(float(np.mean([quality.ssim(s.aliased, s.truth) for s in scenes])), 3)}


@register_bench("mlaa")
def bench_mlaa(ctx: BenchContext) -> list[BenchRecord]:
    size = 64 if ctx.quick else 96
    scenes = shapes2d.shapes(size, quick=ctx.quick)
    low = shapes2d.shapes(size, quick=True, colors=shapes2d.LOW_CONTRAST)
    h, w = (min(ctx.height, 360), min(ctx.width, 640)) if ctx.quick else (ctx.height, ctx.width)
    frame = _frame(w, h)
    rows: list[BenchRecord] = []
    cv2 = ctx.peer("cv2")
    d = shared_dir()
    # the chart's axis: the pooled gain on the shared SMAA cases (on the shapes set when
    # the shared data is absent); damage: RMSE on the already-exact cases
    cases = shared_cases(d) if d is not None else \
        [{"name": s.name, "kind": s.kind, "aliased": s.aliased, "truth": s.truth} for s in scenes]
    val = _validation_cases()
    where = "33 shared SMAA cases" if d is not None else "shapes set (shared data absent)"
    err_name = GAIN
    headline, vheadline = {}, {}
    for name, kw in _settings(ctx.quick):
        args = dict(DEFAULT, **kw)
        if args["edges"] == "depth":
            outs = [mlaa(c["aliased"], **dict(args, depth=_depth_of(c["aliased"]))) for c in cases]
        else:
            outs = [mlaa(c["aliased"], **args) for c in cases]
        sc = score(cases, outs)
        q = quality_of(scenes, **kw)
        q["low_contrast_gain_db"] = quality_of(low, **kw)["edge_gain_mean_db"]
        q.update({k: v for k, v in sc.items() if k not in ("per_kind_db", "damage_lsb")})
        if not kw or kw == {"mode": "article"}:
            q["damage_lsb"] = sc["damage_lsb"]  # (the damage panel shows these two and the peers)
            headline[name] = sc
            vs = score(val, [mlaa(c["aliased"], **args) for c in val])
            vheadline[name] = vs
            q.update({f"validation_{k}": v for k, v in vs.items() if k != "per_kind_db"})
        dev_ms, e2e_ms = _time(frame, ctx, **kw)
        rows.append(BenchRecord("mlaa", name, dev_ms, e2e_ms, sc["pooled_gain_db"], err_name, extra=q,
                                higher_is_better=True))
    none = _none_quality(scenes)
    none.update({"damage_lsb": 0.0})
    rows.append(BenchRecord("mlaa", "no AA (aliased input)", None, None, 0.0, err_name, baseline=True,
                            extra=dict(none, peer_line=True), higher_is_better=True))
    if d is not None:
        for preset in ("low", "high"):
            sc = smaa_score(cases, preset)
            headline[f"SMAA 1x {preset.upper()}"] = sc
            rows.append(BenchRecord("mlaa", f"SMAA 1x {preset.upper()} (smaa.json, untimed)", None, None,
                                    sc["pooled_gain_db"], err_name, baseline=True,
                                    extra={k: v for k, v in sc.items() if k != "per_kind_db"} | {"peer_line": True},
                                    higher_is_better=True))
    if cv2 is not None:
        # a 3x3 Gaussian blur: what "antialiasing by blurring" buys, and what it destroys
        sc = score(cases, [_blur(c["aliased"], cv2) for c in cases])
        headline["OpenCV 3x3 Gaussian blur"] = sc
        vheadline["OpenCV 3x3 Gaussian blur"] = score(val, [_blur(c["aliased"], cv2) for c in val])
        ms, _ = time_host(lambda: cv2.GaussianBlur(frame, (3, 3), 0), repeat=ctx.repeat)
        rows.append(BenchRecord("mlaa", "OpenCV 3x3 Gaussian blur", None, ms, sc["pooled_gain_db"], err_name,
                                baseline=True, extra={k: v for k, v in sc.items() if k != "per_kind_db"},
                                higher_is_better=True))
    vheadline["no AA"] = score(val, [c["aliased"] for c in val])
    # PSNR away from edges (pixels the truth and the input agree on): what a blur costs there
    for r, fn in ((rows[0], lambda a: mlaa(a)), (rows[1], lambda a: mlaa(a, mode="article"))) + \
            (((rows[-1], lambda a: _blur(a, cv2)),) if cv2 is not None else ()):
        ps = [quality.psnr(fn(c["aliased"]), c["truth"], mask=~quality.edge_mask(c["truth"], c["aliased"]))
              for c in val]
        r.extra["validation_psnr_away_from_edges_db"] = round(float(np.mean([min(p, 99.0) for p in ps])), 3)
    # the numpy reference, timed on a crop and scaled to the frame
    crop = frame[: min(h, 256), : min(w, 256)]
    ms, _ = time_host(lambda: ref.mlaa(crop), repeat=1, warmup=0)
    rows.append(BenchRecord("mlaa", "numpy reference (scaled)", None, ms * h * w / crop.shape[0] / crop.shape[1],
                            rows[0].error, err_name, baseline=True, extra={"scaled_from": list(crop.shape[:2])},
                            higher_is_better=True))
    ctx.notes.append(_table_note(f"mlaa on the {where}: edge-PSNR gain over no AA (dB), damage = RMSE on "
                                 "the already-exact rectangle (LSB), per-category means", headline))
    ctx.notes.append(_table_note("mlaa on the held-out validation set (shapes2d.validation; no SMAA output for "
                                 "it): damage = mean RMSE on its already-exact cases", vheadline))
    # the issue's speed bars: fit against article in turn on the shapes frame at 720p and
    # 1080p, and on frames with edges everywhere (noise, grain: MLAA cannot help there, and
    # must not cost much more for it); a flat frame, rows without discontinuities
    sizes = [] if ctx.quick else [(1280, 720), (1920, 1080)]
    frames = [("the shapes frame", _frame(sw, sh), None) for sw, sh in sizes]
    frames += [(content, img, content) for content, img in noise_frames(w, h).items()]
    rounds = 3 if ctx.quick else 5
    for what, img, content in frames:
        b = _speed_rows(ctx, rows, img, content, rounds)
        ctx.notes.append(f"mlaa on {what} at {img.shape[1]}x{img.shape[0]}, device ms (best of {rounds} rounds in turn): "
                         f"fit {b['fit'][0]:.2f}, article {b['article'][0]:.2f}, ratio {b['fit'][0] / b['article'][0]:.2f} "
                         f"(process CPU ms {b['fit'][2]:.1f} / {b['article'][2]:.1f}, "
                         f"ratio {b['fit'][2] / b['article'][2]:.2f})")
    rows[0].extra["flat_frame_device_ms"] = round(_time(np.zeros((h, w, 4), np.uint8), ctx)[0], 3)
    ctx.notes.append(f"mlaa device ms at {w}x{h}: shapes frame {rows[0].device_ms:.2f}, flat frame "
                     f"{rows[0].extra['flat_frame_device_ms']:.2f}")
    if ctx.quick:
        ctx.notes.append(f"mlaa --quick: timed on a {w}x{h} frame, quality on the small shapes set")
    _failures(ctx, size)
    return rows
