"""Cellular benchmark: throughput of each search mode against its mismatch rate, FastNoise
Lite's cellular measured side by side, and the 3x3 failure curve (mismatch rate against
jitter). Mismatch rate: exact and 5x5 against brute force (small domain), 3x3 and 5x5
against exact on 256 x 256 cells (see ``_rates``); brute force is the reference (0)."""

from __future__ import annotations

import numpy as np

from ..effects.cellular import cellular, cellular3_at, cellular_at
from ..runtime import get_device
from ..timing import time_call, time_host
from . import BenchContext, BenchRecord, FailureSeries, register_bench

SEARCHES = ("3x3", "5x5", "exact", "brute")


def _rates(total: int, feature: str, metric: str, jitter: float, per_call: int = 1_000_000):
    """Mismatch rates over ``total`` uniform samples.

    ``exact`` (and ``5x5``) against brute force on a 6 x 6 domain (brute force costs
    O(cells^2) per sample), one seed per million samples so many point configurations;
    then ``3x3`` and ``5x5`` against ``exact`` on 256 x 256 cells, where far more
    configurations occur (3x3's euclidean F1 failures are rare: a few per million)."""
    rng = np.random.default_rng(12345)
    wrong = {"exact": 0, "5x5 small": 0, "3x3": 0, "5x5": 0}
    done, seed = 0, 100
    while done < total:
        n = min(per_call, total - done)
        small = (rng.random((n, 2)) * 6).astype(np.float32)
        b = cellular_at(small, 6, feature, metric, jitter, "brute", seed=seed)
        wrong["exact"] += int((cellular_at(small, 6, feature, metric, jitter, "exact", seed=seed) != b).sum())
        wrong["5x5 small"] += int((cellular_at(small, 6, feature, metric, jitter, "5x5", seed=seed) != b).sum())
        big = (rng.random((n, 2)) * 256).astype(np.float32)
        e = cellular_at(big, 256, feature, metric, jitter, "exact", seed=seed)
        for m in ("3x3", "5x5"):
            wrong[m] += int((cellular_at(big, 256, feature, metric, jitter, m, seed=seed) != e).sum())
        done += n
        seed += 1
    return {m: w / total for m, w in wrong.items()}


def _fastnoise(ctx: BenchContext, h: int, w: int, cells: int, feature: str):
    fnl_mod = ctx.peer("pyfastnoiselite.pyfastnoiselite")
    if fnl_mod is None:
        return None
    n = fnl_mod.FastNoiseLite(0)
    n.noise_type = fnl_mod.NoiseType.NoiseType_Cellular
    n.frequency = cells / w
    n.cellular_distance_function = fnl_mod.CellularDistanceFunction.CellularDistanceFunction_Euclidean
    rt = fnl_mod.CellularReturnType
    n.cellular_return_type = rt.CellularReturnType_Distance if feature == "f1" else rt.CellularReturnType_Distance2
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    coords = np.ascontiguousarray(np.stack([xs.ravel() + 0.5, ys.ravel() + 0.5]))
    ms, _ = time_host(lambda: n.gen_from_coords(coords), repeat=max(3, ctx.repeat // 2))
    return ms


@register_bench("cellular")
def bench_cellular(ctx: BenchContext) -> list[BenchRecord]:
    dev = get_device()
    rows: list[BenchRecord] = []
    h, w = (512, 512) if ctx.quick else (ctx.height, ctx.width)
    cells = 32 if ctx.quick else 64
    n_err = 100_000 if ctx.quick else 10_000_000
    rep = 3 if ctx.quick else ctx.repeat
    for feature in ("f1", "f2"):
        rates = _rates(n_err, feature, "euclidean", 1.0)
        rates["brute"] = 0.0
        fnl_ms = _fastnoise(ctx, h, w, cells, feature)
        for search in SEARCHES:
            th, tw = (h, w) if search != "brute" else (64, 64)  # brute: O(cells^2) per pixel
            dev_ms, e2e_ms, _ = time_call(
                lambda: cellular((th, tw), cells, feature, search=search, normalize=False,
                                 to_device=True),
                repeat=rep if search != "brute" else 1, device=dev)
            scale = (h * w) / (th * tw)
            msps = th * tw / dev_ms / 1e3
            extra = {"Msamples_per_s": round(msps, 2), "mismatch_samples": n_err}
            if search in ("exact", "5x5"):
                extra["mismatch_vs_brute_6x6_cells"] = rates["exact" if search == "exact" else "5x5 small"]
            if scale != 1:
                extra["timed_size"] = [th, tw]
            if fnl_ms is not None:
                extra["vs_fastnoiselite"] = round(msps / (h * w / fnl_ms / 1e3), 2)
            rows.append(BenchRecord("cellular", f"{search} {feature}", dev_ms * scale,
                                    e2e_ms * scale, rates[search], "mismatch rate",
                                    extra=extra))
        if fnl_ms is not None:
            rows.append(BenchRecord(
                "cellular", f"FastNoise Lite {feature.upper()}", None, fnl_ms, None,
                "mismatch rate", baseline=True,
                extra={"Msamples_per_s": round(h * w / fnl_ms / 1e3, 2),
                       "note": "exact because its jitter is capped at a 0.437 disk"}))
    if ctx.peer("pyfastnoiselite") is None:
        ctx.notes.append("pyfastnoiselite not installed: `pip install pyfastnoiselite` for the peer rows")
    # normalised texture end to end (kernel + bounds reduction + normalise pass)
    dev_ms, e2e_ms, _ = time_call(lambda: cellular((h, w), cells, "f2-f1"), repeat=rep, device=dev)
    ctx.notes.append(f"cellular: {w}x{h} texture, {cells} cells across; brute force timed on "
                     "64x64 pixels and scaled (it costs O(cells^2) per pixel); FastNoise Lite "
                     "runs on one thread, the OpenCL device on every core")
    rows.append(BenchRecord("cellular", "exact f2-f1 normalised", dev_ms, e2e_ms, 0.0,
                            "mismatch rate", extra={"size": [h, w]}))
    rows += exact3d_rows(ctx)
    ctx.failures.append(_failure_curve(ctx))
    return rows


def exact3d_rows(ctx: BenchContext, per_call: int = 250_000) -> list[BenchRecord]:
    """3D exact search against brute force at full jitter: mismatches over 10^6 uniform
    samples per metric (F1 and F2), on 4 x 4 x 4 cells (brute force costs O(cells^3) per
    sample), a new seed per call; and 3x3x3's mismatches on the same samples."""
    total = 100_000 if ctx.quick else 1_000_000
    rng = np.random.default_rng(31)
    rows = []
    for metric in ("euclidean", "manhattan", "chebyshev"):
        wrong = {"exact": 0, "3x3": 0}
        done, seed, ms = 0, 40, 0.0
        while done < total:
            n = min(per_call, total - done)
            s = (rng.random((n, 3)) * 4).astype(np.float32)
            for feature in ("f1", "f2"):
                b = cellular3_at(s, 4, feature, metric, 1.0, "brute", seed=seed)
                d_ms, _, e = time_call(lambda: cellular3_at(s, 4, feature, metric, 1.0, "exact",
                                                            seed=seed), repeat=1)
                ms += d_ms
                wrong["exact"] += int((e != b).sum())
                wrong["3x3"] += int((cellular3_at(s, 4, feature, metric, 1.0, "3x3",
                                                  seed=seed) != b).sum())
            done += n
            seed += 1
        rows.append(BenchRecord("cellular", f"3D exact {metric} F1+F2", None, None,
                                wrong["exact"] / (2 * total), "mismatch rate",
                                extra={"samples": total, "mismatches_vs_brute": wrong["exact"],
                                       "mismatches_3x3x3": wrong["3x3"],
                                       "exact_device_ms_total": round(ms, 1), "cells": [4, 4, 4]}))
    return rows


def _failure_curve(ctx: BenchContext) -> FailureSeries:
    """3x3 mismatch rate (against exact, itself checked against brute above and in the
    tests) as jitter grows, on 128 x 128 cells: zero up to the provable thresholds (2/3
    euclidean, 1/2 manhattan), then rising."""
    n = 200_000 if ctx.quick else 2_000_000
    jitters = [0.4, 0.5, 0.55, 0.6, 0.65, 2 / 3, 0.7, 0.75, 0.8, 0.9, 1.0]
    rng = np.random.default_rng(7)
    cells = (128, 128)
    s = (rng.random((n, 2)) * cells).astype(np.float32)
    series = {}
    for metric in ("euclidean", "manhattan"):
        for feature in ("f1", "f2"):
            ys = []
            for j in jitters:
                e = cellular_at(s, cells, feature, metric, j, "exact", seed=5)
                ys.append(float((cellular_at(s, cells, feature, metric, j, "3x3", seed=5) != e).mean()))
            series[f"{metric} {feature.upper()}"] = (list(jitters), ys)
    return FailureSeries("cellular", "3x3 search: mismatch rate vs jitter", "jitter (fraction of a cell)",
                         f"mismatch rate ({n} samples)", series, log_y=True)
