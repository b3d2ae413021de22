"""Noise benchmark, side by side in one run:

* 2D noise images (``perlin``) and 3D improved-noise slices against FastNoise Lite's
  Perlin (``pyfastnoiselite``, a whole grid in one ``gen_from_coords`` call, coordinates
  built before timing) at the same frequency; throughput in M samples/s and the ratio.
* Moving noise (one table step + one 2D frame) against slicing 3D improved noise in time
  (one frame at z = t): the article's "about half the cost" claim, as a ratio; and the
  same per sample at arbitrary points (4 corners against 8).
* ``improved_noise`` at arbitrary points, double and float32, against FastNoise Lite's 3D
  Perlin at the same points.
* Procedural noise (:class:`gpgpu_fx.Noise`): every lattice type, alone and under each
  fractal (3 octaves), and domain-warped fBm, on a 4K image and on a 128 x 256 x 256
  volume (8.4 M voxels), against FastNoise Lite's same type and fractal (2D, or 3D with
  rotation None: its default OpenSimplex2 orientation, ours too) on the same samples, in
  turn; FastNoise Lite on one thread and split over one worker process per core (its best
  is the baseline); error against the numpy reference on a crop. pyfastnoiselite exposes
  no domain warp, so its warped fBm is composed from its noise calls (one displacement
  per axis and warp octave, then the fBm).
* 3D simplex continuity: steps across the planes where OpenSimplex2's vertex choice
  changes over steps at random points, ours and FastNoise Lite's.
* Failure curve: float32 error against coordinate magnitude, with plain float32
  coordinates, coordinates wrapped by 256 then rounded to float32, and the host split into
  lattice cell + fraction that ``precision="float"`` uses.
"""

from __future__ import annotations

import numpy as np

from ..effects import noise as N
from ..effects.procedural import Noise
from ..reference import noise as R
from ..reference import procedural as RP
from . import _fnl as fnl_peer
from ..runtime import get_device
from ..timing import time_call, time_host, time_interleaved
from . import BenchContext, BenchRecord, FailureSeries, register_bench

EFFECT = "noise"
ERR = "max |err| vs float64 reference"


def _interleaved(dev, fns: dict, repeat: int) -> dict[str, float]:
    """Best time of each callable, run in turn within each repeat (``time_interleaved``):
    device time (sum of kernel events) for device callables, wall time for host ones
    (name starting with "host:")."""
    t = time_interleaved(fns, repeat, warmup=1, device=dev)
    return {k: v[1] if k.startswith("host:") else v[0] for k, v in t.items()}


def _msps(n: int, ms: float | None) -> float | None:
    return None if not ms else round(n / ms / 1e3, 1)


def _fnl(ctx: BenchContext, kind: str, freq: float):
    mod = ctx.peer("pyfastnoiselite.pyfastnoiselite")
    if mod is None:
        return None
    gen = mod.FastNoiseLite(0)
    gen.noise_type = getattr(mod.NoiseType, kind)
    gen.frequency = freq
    return gen


def _grid_coords(h: int, w: int) -> np.ndarray:
    # FastNoise Lite samples at the coordinates times its frequency; pixel centres as ours
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32) + np.float32(0.5)
    return np.ascontiguousarray(np.stack([xs.ravel(), ys.ravel()]))


def _image_rows(ctx, dev, h, w, scales) -> list[BenchRecord]:
    rows: list[BenchRecord] = []
    n = h * w
    crop = (min(h, 128), min(w, 192))
    coords = _grid_coords(h, w)
    cxs = R.pixel_coords(crop[1], 1.0, 0.0).astype(np.float64)
    cys = R.pixel_coords(crop[0], 1.0, 0.0).astype(np.float64)
    for scale in scales:
        fns = {
            "perlin": lambda: N.perlin((h, w), scale, to_device=True, device=dev),
            "host:perlin e2e": lambda: N.perlin((h, w), scale, device=dev),
            "slice": lambda: N.improved_noise_slice((h, w), scale, 0.5, to_device=True, device=dev),
        }
        fnl = _fnl(ctx, "NoiseType_Perlin", 1.0 / scale)
        if fnl is not None:
            fns["host:fnl"] = lambda: fnl.gen_from_coords(coords)
        t = _interleaved(dev, fns, ctx.repeat)
        fnl_ms = t.get("host:fnl")
        if fnl_ms is not None:
            rows.append(BenchRecord(EFFECT, f"FastNoiseLite Perlin 2D s{scale:g}", None, fnl_ms,
                                    None, ERR, baseline=True,
                                    extra={"Msamples_s": _msps(n, fnl_ms), "threads": 1}))
        err = float(np.abs(N.perlin(crop, scale, device=dev) - R.perlin(crop, scale)).max())
        d_ms, e_ms = t["perlin"], t["host:perlin e2e"]
        extra = {"Msamples_s": _msps(n, d_ms), "Msamples_s_e2e": _msps(n, e_ms)}
        if fnl_ms:
            extra["x_fastnoiselite"] = round(fnl_ms / d_ms, 2)
            extra["x_fastnoiselite_e2e"] = round(fnl_ms / e_ms, 2)
        rows.append(BenchRecord(EFFECT, f"perlin 2D s{scale:g}", d_ms, e_ms, err, ERR, extra=extra))

        ref = R.improved_noise(cxs[None, :] / scale, cys[:, None] / scale, 0.5)
        err = float(np.abs(N.improved_noise_slice(crop, scale, 0.5, device=dev) - ref).max())
        d_ms = t["slice"]
        extra = {"Msamples_s": _msps(n, d_ms)}
        if fnl_ms:
            extra["x_fastnoiselite"] = round(fnl_ms / d_ms, 2)
        rows.append(BenchRecord(EFFECT, f"improved 3D slice s{scale:g}", d_ms, None, err, ERR,
                                extra=extra))
    return rows


def _dynamic_rows(ctx, dev, h, w, scale: float, octaves: int) -> list[BenchRecord]:
    dn = N.DynamicNoise((h, w), scale, seed=1, octaves=octaves, device=dev)
    z = [0.0]

    def slice_frame():
        z[0] += 0.05  # time as the third coordinate
        return N.improved_noise_slice((h, w), scale, z[0], to_device=True, device=dev)

    t = _interleaved(dev, {"dyn": lambda: dn.step().image(to_device=True), "slice": slice_frame},
                     ctx.repeat)
    ratio = round(t["dyn"] / t["slice"], 3)
    # accuracy of a frame: a crop with the same table, against the numpy reference
    crop = (min(h, 128), min(w, 192))
    small = N.DynamicNoise(crop, scale, seed=1, octaves=octaves, device=dev).step(dn.time)
    err = float(np.abs(small.image() - R.perlin(crop, scale, octaves=octaves, seed=1,
                                                 table=small.table)).max())
    return [
        BenchRecord(EFFECT, f"moving noise frame s{scale:g}", t["dyn"], None, err, ERR,
                    extra={"vs_3d_slice": ratio, "Msamples_s": _msps(h * w, t["dyn"])}),
        BenchRecord(EFFECT, f"3D slice frame s{scale:g} (time = z)", t["slice"], None, None, ERR,
                    baseline=True, extra={"Msamples_s": _msps(h * w, t["slice"])}),
    ]


def _dynamic_point_rows(ctx, dev, n: int) -> list[BenchRecord]:
    """The article's cost claim in its own terms, per sample: one step of moving noise
    plus 2D noise at n points (4 corners) against 3D improved noise at (x, y, t) (8
    corners), both on float32 coordinates near the origin, same points."""
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 200, n).astype(np.float32)
    y = rng.uniform(0, 200, n).astype(np.float32)
    dn = N.DynamicNoise((1, 1), 1.0, seed=1, device=dev)
    z = [np.float32(0.5)]

    def slice_points():
        z[0] = np.float32(z[0] + 0.05)
        return N.improved_noise_float_raw(x, y, np.full(n, z[0], np.float32), device=dev)

    t = _interleaved(dev, {"dyn": lambda: dn.step().sample(x, y), "3d": slice_points}, ctx.repeat)
    return [
        BenchRecord(EFFECT, "moving noise points (step + 2D)", t["dyn"], None, None, ERR,
                    extra={"vs_3d_points": round(t["dyn"] / t["3d"], 3),
                           "Msamples_s": _msps(n, t["dyn"])}),
        BenchRecord(EFFECT, "improved 3D points at (x, y, t)", t["3d"], None, None, ERR,
                    baseline=True, extra={"Msamples_s": _msps(n, t["3d"])}),
    ]


def _point_rows(ctx, dev, n: int) -> list[BenchRecord]:
    rng = np.random.default_rng(2)
    pts = rng.uniform(-200, 200, (3, n))
    ref = R.improved_noise(*pts)
    rows: list[BenchRecord] = []
    fnl = _fnl(ctx, "NoiseType_Perlin", 1.0)
    fnl_ms = None
    if fnl is not None:
        c32 = np.ascontiguousarray(pts.astype(np.float32))
        fnl_ms, _ = time_host(lambda: fnl.gen_from_coords(c32), repeat=max(2, ctx.repeat // 2))
        rows.append(BenchRecord(EFFECT, "FastNoiseLite Perlin 3D points", None, fnl_ms, None, ERR,
                                baseline=True, extra={"Msamples_s": _msps(n, fnl_ms), "threads": 1}))
    precs = ["float"] + (["double"] if dev.info.fp64 else [])
    for prec in precs:
        d_ms, e_ms, out = time_call(lambda: N.improved_noise(*pts, precision=prec, device=dev),
                                    repeat=max(2, ctx.repeat // 2), device=dev)
        extra = {"Msamples_s": _msps(n, d_ms), "Msamples_s_e2e": _msps(n, e_ms)}
        if fnl_ms:
            extra["x_fastnoiselite_e2e"] = round(fnl_ms / e_ms, 2)
        rows.append(BenchRecord(EFFECT, f"improved_noise points {prec}", d_ms, e_ms,
                                float(np.abs(out - ref).max()), ERR, extra=extra))
    return rows


def float32_error_series(dev, per_decade: int = 2, samples: int = 20000,
                         top: float = 1e6) -> FailureSeries:
    """Max float32 error against coordinate magnitude, three ways of feeding float32."""
    rng = np.random.default_rng(4)
    mags = [10.0 ** (k / per_decade) for k in range(0, int(np.log10(top) * per_decade) + 1)]
    series: dict[str, tuple[list[float], list[float]]] = {
        "float32 coordinates (no wrap)": ([], []),
        "wrapped by 256 in double, then float32": ([], []),
        "host split: cell mod 256 + float32 fraction (ours)": ([], []),
        "2e-6 bar": ([], []),
    }
    for m in mags:
        pts = rng.uniform(0.5, 1.0, (3, samples)) * m * rng.choice([-1.0, 1.0], (3, samples))
        ref = R.improved_noise(*pts)
        errs = [
            np.abs(N.improved_noise_float_raw(*pts, device=dev) - ref).max(),
            np.abs(N.improved_noise_float_raw(*np.mod(pts, R.PERIOD), device=dev) - ref).max(),
            np.abs(N.improved_noise(*pts, precision="float", device=dev) - ref).max(),
            2e-6,
        ]
        for (xs, ys), e in zip(series.values(), errs):
            xs.append(m)
            ys.append(float(e))
    return FailureSeries(EFFECT, "float32 improved noise: error vs coordinate magnitude",
                         "coordinate magnitude", ERR, series, log_x=True, log_y=True)


FNL_TYPES = {"value": "Value", "value_cubic": "ValueCubic", "perlin": "Perlin",
             "opensimplex2": "OpenSimplex2", "opensimplex2s": "OpenSimplex2S"}
FNL_FRACTALS = {"none": "None", "fbm": "FBm", "ridged": "Ridged", "pingpong": "PingPong"}
PROC_ERR = "max |err| vs numpy reference"
# the 3D rows' volume: 8.4 M voxels, about a 4K frame's 8.3 M pixels
VOLUME = (128, 256, 256)


def _fnl_settings(desc: Noise) -> dict:
    return {"noise_type": "NoiseType_" + FNL_TYPES[desc.type], "frequency": desc.frequency,
            "fractal_type": "FractalType_" + FNL_FRACTALS[desc.fractal],
            "fractal_octaves": desc.octaves, "seed": desc.seed}


# FastNoise Lite's 3D rotation for the comparison: None, under which it turns OpenSimplex2/2S
# by its default half turn about (1, 1, 1), the orientation our 3D simplex types use
FNL_ROTATION_3D = "RotationType3D_None"


def _fnl_warped(peer, desc: Noise):
    """FastNoise Lite's progressive warp of desc, composed from gen_from_coords: per warp
    octave one displacement call per axis at the current coordinates, then the fBm call."""
    dims = peer.coords.shape[0]
    base = {"noise_type": "NoiseType_" + FNL_TYPES[desc.warp_type]}
    amp0 = desc.warp_amp / sum(desc.gain ** k for k in range(desc.warp_octaves))
    gens = []
    for k in range(desc.warp_octaves):
        f = desc.frequency * desc.lacunarity ** k
        gens.append(([fnl_peer.make({**base, "frequency": f, "seed": desc.seed + dims * k + a})
                      for a in range(dims)], amp0 * desc.gain ** k))
    final = fnl_peer.make(_fnl_settings(desc.replace(warp="none")))

    def run():
        c = peer.coords.copy()
        for axes, a in gens:
            disp = [g.gen_from_coords(c) for g in axes]
            for ax, dv in enumerate(disp):
                c[ax] += a * dv
        return final.gen_from_coords(c)

    return run


def _cases(dims: int) -> list[Noise]:
    """Every type alone and under each fractal (3 octaves), and warped fBm."""
    cases = [Noise(type=t, frequency=0.01) for t in FNL_TYPES]
    cases += [Noise(type=t, frequency=0.01, fractal=f, octaves=3)
              for f in ("fbm", "ridged", "pingpong") for t in FNL_TYPES]
    cases.append(Noise(type="opensimplex2", frequency=0.01, fractal="fbm", octaves=3,
                       warp="progressive", warp_type="opensimplex2", warp_amp=30.0,
                       warp_octaves=3))
    return cases


def procedural_rows(ctx: BenchContext, dev, shape) -> list[BenchRecord]:
    """Every type under every fractal, and warped fBm, on an ``(H, W)`` image or a
    ``(D, H, W)`` volume, beside FastNoise Lite (module notes)."""
    rows: list[BenchRecord] = []
    dims = len(shape)
    n = int(np.prod(shape))
    crop = (min(shape[0], 96), min(shape[1], 128)) if dims == 2 else \
        tuple(min(s, c) for s, c in zip(shape, (8, 24, 32)))
    tag = "" if dims == 2 else "3D "
    peers = {}
    if fnl_peer.available():
        # the sample centres in the output's row-major order, x first
        coords = np.stack([np.broadcast_to(c, shape).ravel() for c in RP.sample_grid(shape)])
        peers = {1: fnl_peer.Peer(coords, 1)}
        if fnl_peer.cores() > 1:
            peers[fnl_peer.cores()] = fnl_peer.Peer(coords, fnl_peer.cores())
    rep = max(2, ctx.repeat // 2)
    try:
        for d in _cases(dims):
            name = f"{tag}{d.type} {d.fractal}" + (f" x{d.octaves}" if d.fractal != "none" else "")
            if d.warp != "none":
                name = f"{tag}warped {name[len(tag):]} ({d.warp} x{d.warp_octaves})"
            settings = _fnl_settings(d)
            if dims == 3:
                settings["rotation_type_3d"] = FNL_ROTATION_3D
            fns = {"dev": lambda: d.image(shape, to_device=True, device=dev),
                   "host:e2e": lambda: d.image(shape, device=dev)}
            for p, peer in peers.items():
                fns[f"host:fnl{p}"] = (_fnl_warped(peer, d) if d.warp != "none" and p == 1
                                       else peer.generator(settings)
                                       if d.warp == "none" else None)
            fns = {k: v for k, v in fns.items() if v is not None}
            t = _interleaved(dev, fns, rep)
            err = float(np.abs(d.image(crop, device=dev) - RP.image(crop, **d.to_dict())).max())
            extra = {"Msamples_s": _msps(n, t["dev"]), "Msamples_s_e2e": _msps(n, t["host:e2e"]),
                     "shape": list(shape)}
            fnl = {int(k[8:]): v for k, v in t.items() if k.startswith("host:fnl")}
            if fnl:
                best_p = min(fnl, key=fnl.get)
                extra.update({"fnl_ms": {str(p): round(v, 1) for p, v in fnl.items()},
                              "fnl_best_processes": best_p,
                              "x_fastnoiselite": round(fnl[best_p] / t["dev"], 2),
                              "x_fastnoiselite_e2e": round(fnl[best_p] / t["host:e2e"], 2)})
                base_extra = {"processes": best_p, "fnl_ms": extra["fnl_ms"],
                              "composed_warp": d.warp != "none"}
                if dims == 3:
                    base_extra["rotation_type_3d"] = FNL_ROTATION_3D
                rows.append(BenchRecord(EFFECT, f"FastNoiseLite {name}", None, fnl[best_p],
                                        None, PROC_ERR, baseline=True, extra=base_extra,
                                        group=d.type))
            variant = f"{tag}{'warped ' if d.warp != 'none' else ''}{d.fractal}"
            rows.append(BenchRecord(EFFECT, name, t["dev"], t["host:e2e"], err, PROC_ERR,
                                    extra=extra, group=d.type, variant=variant))
    finally:
        for peer in peers.values():
            peer.close()
    return rows


def simplex3_continuity_rows(ctx: BenchContext, dev, m: int = 20000) -> list[BenchRecord]:
    """Jumps of 3D OpenSimplex2/2S where the vertex choice changes: the largest step across
    the planes where two of a point's offsets from its nearest BCC point tie (OpenSimplex2
    switches the neighbour it takes there), over the 99.9th percentile of the steps at
    random points, for a step of 2^-16 at frequency 1; ours beside FastNoise Lite's
    (rotation None). A continuous noise stays near 1; a jump shows as a large ratio and its
    size (on the [-1, 1] scale) as max_jump."""
    rng = np.random.default_rng(17)
    eps = 2.0**-16
    base = rng.integers(-2, 2, (3, m)).astype(np.float64)
    a = rng.uniform(0.05, 0.49, m)
    border = base + np.stack([a, a, a * rng.uniform(0, 0.5, m)])
    rand = base + rng.uniform(0, 1, (3, m))
    nrm = np.broadcast_to((np.array([1.0, -1.0, 0.0]) / np.sqrt(2))[:, None], (3, m))
    rot = [np.stack(RP.bcc_rotate(*v)) for v in (border, rand, nrm)]

    def steps(fn):
        out = []
        for p in rot[:2]:
            lo = np.ascontiguousarray((p - eps * rot[2]).astype(np.float32))
            hi = np.ascontiguousarray((p + eps * rot[2]).astype(np.float32))
            out.append(np.abs(fn(hi).astype(np.float64) - fn(lo)))
        # a few random points straddle a border too: their 99.9th percentile is the slope
        return out[0].max(), float(np.percentile(out[1], 99.9))

    rows = []
    for t in ("opensimplex2", "opensimplex2s"):
        d = Noise(type=t, frequency=1.0, seed=6)
        peers = {"ours": lambda c: d.at(*c, device=dev)}
        if fnl_peer.available():
            f = fnl_peer.make({"noise_type": "NoiseType_" + FNL_TYPES[t], "frequency": 1.0,
                               "seed": 6, "rotation_type_3d": FNL_ROTATION_3D})
            peers["FastNoiseLite"] = f.gen_from_coords
        for who, fn in peers.items():
            jump, smooth = steps(fn)
            rows.append(BenchRecord(EFFECT, f"{who} 3D {t} continuity", None, None,
                                    float(jump / smooth), "border step / random step",
                                    baseline=who != "ours",
                                    extra={"max_jump": round(float(jump), 6),
                                           "random_step_p99_9": round(float(smooth), 6),
                                           "step": eps, "points": m}))
    return rows


@register_bench(EFFECT)
def bench_noise(ctx: BenchContext) -> list[BenchRecord]:
    dev = get_device()
    h, w = (min(ctx.height, 270), min(ctx.width, 480)) if ctx.quick else (ctx.height, ctx.width)
    scales = [32.0] if ctx.quick else [4.0, 8.0, 32.0, 128.0]
    rows = procedural_rows(ctx, dev, (h, w))
    vol = (16, 64, 64) if ctx.quick else VOLUME
    rows += procedural_rows(ctx, dev, vol)
    rows += simplex3_continuity_rows(ctx, dev)
    rows += _image_rows(ctx, dev, h, w, scales)
    rows += _dynamic_rows(ctx, dev, h, w, 32.0, 1)
    if not ctx.quick:
        rows += _dynamic_rows(ctx, dev, h, w, 8.0, 1)
    rows += _dynamic_point_rows(ctx, dev, 100_000 if ctx.quick else 2_000_000)
    rows += _point_rows(ctx, dev, 100_000 if ctx.quick else 2_000_000)
    ctx.failures.append(float32_error_series(dev, per_decade=1 if ctx.quick else 2,
                                             samples=2000 if ctx.quick else 20000))
    if _fnl(ctx, "NoiseType_Perlin", 1.0) is None:
        ctx.notes.append("pyfastnoiselite not installed: `pip install pyfastnoiselite` for the peer rows")
    else:
        ctx.notes.append("noise: FastNoise Lite's gen_from_coords holds the GIL (one thread per "
                         "process); the procedural rows time it in this process and split over "
                         f"{fnl_peer.cores()} worker processes and take the faster; the older Perlin "
                         "rows use one thread; our kernels use every core of the device")
    return rows
