"""Grayscale benchmark: each method on RGBA8 (and float32), against the numpy reference
and OpenCV's cvtColor, timed in turn within each repeat so the ratios hold on a busy box."""

from __future__ import annotations

import numpy as np

from ..effects.grayscale import grayscale
from ..image import DeviceImage
from ..reference.grayscale import grayscale as ref_grayscale
from ..runtime import get_device
from ..timing import time_host, time_interleaved
from . import BenchContext, BenchRecord, FailureSeries, register_bench


@register_bench("grayscale")
def bench_grayscale(ctx: BenchContext) -> list[BenchRecord]:
    rng = np.random.default_rng(1)
    h, w = (360, 640) if ctx.quick else (ctx.height, ctx.width)  # --quick: a smoke run
    img = rng.integers(0, 256, (h, w, 4), dtype=np.uint8)
    imgf = img.astype(np.float32) / 255.0
    dev = get_device()
    d_img = DeviceImage.from_numpy(img, dev)
    d_f = DeviceImage.from_numpy(imgf, dev)
    cv2 = ctx.peer("cv2")
    calls = {}
    for method in ("seed", "rec709", "rec601"):
        calls[f"{method} u8 dev"] = lambda m=method: grayscale(d_img, m)
        calls[f"{method} u8 e2e"] = lambda m=method: grayscale(img, m)
    for method in ("seed", "rec601"):
        calls[f"{method} f32 dev"] = lambda m=method: grayscale(d_f, m)
        calls[f"{method} f32 e2e"] = lambda m=method: grayscale(imgf, m)
    if cv2 is not None:
        calls["cv2"] = lambda: cv2.cvtColor(img, cv2.COLOR_RGBA2GRAY)
    t = time_interleaved(calls, repeat=3 if ctx.quick else max(ctx.repeat, 9), device=dev)
    rows: list[BenchRecord] = []
    for method in ("seed", "rec709", "rec601"):
        out = t[f"{method} u8 e2e"][2]
        err = float(np.abs(out.astype(np.int16) - ref_grayscale(img, method).astype(np.int16)).max())
        rows.append(BenchRecord("grayscale", f"{method} u8", t[f"{method} u8 dev"][0],
                                t[f"{method} u8 e2e"][1], err, "max |err| (LSB)"))
    for method in ("seed", "rec601"):
        out = t[f"{method} f32 e2e"][2]
        ref = ref_grayscale(imgf, method)
        err = float((np.abs(out - ref) / np.maximum(np.abs(ref), 1e-12)).max())
        rows.append(BenchRecord("grayscale", f"{method} f32", t[f"{method} f32 dev"][0],
                                t[f"{method} f32 e2e"][1], err, "max rel err (float)"))
    small = img[: min(h, 512), : min(w, 512)]
    ms, _ = time_host(lambda: ref_grayscale(small, "rec601"), repeat=3)
    scale = (h * w) / (small.shape[0] * small.shape[1])
    rows.append(BenchRecord("grayscale", "numpy reference rec601", None, ms * scale, 0.0,
                            "max |err| (LSB)", baseline=True, extra={"scaled_from": list(small.shape[:2])}))
    if cv2 is not None:
        base = t["cv2"][1]
        err = float(np.abs(t["cv2"][2].astype(np.int16) - ref_grayscale(img, "rec601").astype(np.int16)).max())
        rows.append(BenchRecord("grayscale", "OpenCV cvtColor RGBA2GRAY", None, base, err,
                                "max |err| (LSB)", baseline=True))
        for r in rows:
            if not r.baseline and r.setting.endswith("u8"):
                r.extra["device_vs_opencv"] = round(r.device_ms / base, 3)
                r.extra["e2e_vs_opencv"] = round(r.e2e_ms / base, 3)
    else:
        ctx.notes.append("OpenCV not installed: `pip install opencv-python-headless` for the peer row")
    ctx.failures.append(_rounding_curve())
    return rows


def _rounding_curve() -> FailureSeries:
    """Where 8-bit fixed point departs from the float64 formula: the largest error over
    every RGB triple whose brightest component falls in each band of 16 levels."""
    r, g, b = np.meshgrid(*(np.arange(0, 256, 3, dtype=np.uint8),) * 3, indexing="ij")
    img = np.stack([r.ravel(), g.ravel(), b.ravel()], -1).reshape(-1, 1, 3)
    top = img.max(axis=2).ravel() // 16
    series = {}
    for method in ("seed", "rec709", "rec601"):
        err = np.abs(grayscale(img, method).astype(int) - ref_grayscale(img, method).astype(int)).ravel()
        series[method] = (list(range(0, 256, 16)), [int(err[top == k].max()) for k in range(16)])
    return FailureSeries("grayscale", "8-bit fixed point vs the float64 formula",
                         "brightest input component (band start)", "max |error| (LSB)", series)
