"""The ceiling of screen-space AO: how close can any method that reads only the G-buffer
come to ray-traced AO?

    python benchmarks/ssao_ceiling.py [--rays 256] [--steps 24] [--scenes box ...]
    python benchmarks/ssao_ceiling.py --cycles [FILE.exr ...] [--json benchmarks/data/ceilings.json]
    python benchmarks/ssao_ceiling.py --random [--json benchmarks/data/ceilings.json]

For every foreground pixel this traces cosine-weighted rays of the truth's length but
against the screen instead of the scene: a ray point is inside an object when it lies
behind the visible surface of the pixel it projects to and by less than a thickness T
(the usual screen-space ray-marching test, e.g. McGuire and Mara, "Efficient GPU
Screen-Space Ray Tracing", JCGT 2014). The surface depth there is exact, not the pixel's
depth: the eye ray through the point meets that pixel's own tangent plane (from its
position and normal), so no quantisation error enters. With ``back`` (analytic scenes),
the thickness is exact too: inside means between the front and the back face seen at that
pixel (the back-face buffer). What is left is what the screen cannot hold: surfaces
hidden behind others and surfaces off screen. All thicknesses are marched at once: a ray
is blocked at thickness T when its smallest gap behind a seen surface is below T.

Analytic scenes (default): the held-out rendering the accuracy bar reads (160x120), rays of
the calibration's length; prints RMSE / correlation against the ray-traced truth per
scene and thickness.

``--random``: the random analytic validation set (:mod:`gpgpu_fx.scenes.random_scenes`), each
scene at its own ray length, thicknesses in units of its object size, and the back faces.

``--cycles``: every Cycles G-buffer given (default: ``../shared/data/blender`` and the
renders of ``benchmarks/cycles_scenes.py`` in ``benchmarks/data/cycles`` and
:func:`gpgpu_fx.scenes.cycles.cache_dir`), at full resolution, rays capped at the file's AO
distance, compared with its AO pass (1 = open) over foreground pixels. The ceiling of a
scene is the best correlation over the thicknesses; each scene's figures are merged into
the JSON file (``--json``) as ``{"cycles": {name: {...}}}``, which the calibration and the
bench read through :func:`gpgpu_fx.scenes.cycles.ceilings`.

``--edge clamp`` (with ``--cycles``): a ray point off screen is tested against the tangent
plane of the nearest edge pixel instead of hiding nothing, as if the surface at the edge went
on (what the estimator's clamp to edge assumes, more fully); merged into the JSON's
``cycles_edge_clamp`` section. The calibration and the bench read the open ceilings.

Cost: numpy, one core; the seconds per scene are printed (and kept in the JSON);
``--rays 64`` for a quick look.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
THICKNESS = (0.25, 0.5, 1.0, math.inf)          # the analytic default (boxes 0.7-1.2 deep)
CYCLES_THICKNESS = (0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.0, math.inf)
CHUNK = 2048                                     # pixels marched together


def _cosine_rays(n: np.ndarray, rays: int, rng: np.random.Generator, phase: np.ndarray) -> np.ndarray:
    """Stratified cosine-weighted directions about each normal (pixels x rays x 3), the
    tangent frame of Duff et al. (JCGT 2017), each pixel's set turned by its own ``phase``
    (in turns) so the pattern's bias becomes noise instead of structure; the strata's
    jitter comes from ``rng`` (the same for every pixel)."""
    s = max(1, int(round(math.sqrt(rays))))
    u1 = ((np.arange(s)[:, None] + rng.random((s, s))) / s).ravel()
    u2 = ((np.arange(s)[None, :] + rng.random((s, s))) / s).ravel()
    phi = 2 * np.pi * (u2[None, :] + phase[:, None])
    r = np.sqrt(u1)[None, :]
    lx, ly, lz = r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u1)[None, :]
    sg = np.where(n[:, 2] >= 0, 1.0, -1.0)
    a = -1.0 / (sg + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t1 = np.stack([1 + sg * n[:, 0] ** 2 * a, sg * b, -sg * n[:, 0]], 1)
    t2 = np.stack([b, sg + n[:, 1] ** 2 * a, -n[:, 1]], 1)
    return t1[:, None] * lx[..., None] + t2[:, None] * ly[..., None] + n[:, None] * lz[..., None]


def march(P: np.ndarray, N: np.ndarray, mask: np.ndarray, focal: float, ray_len: float,
          thicknesses, *, rays: int = 256, steps: int = 24, seed: int = 0,
          zback: np.ndarray | None = None, edge: str = "open") -> dict:
    """Screen-marched occlusion of each foreground pixel of a view-space G-buffer (camera
    looking down +z, y down, principal point at the centre, ``focal`` in pixels) for every
    thickness in ``thicknesses`` (and ``"back"`` when ``zback``, the back-face depth, is
    given): dict of H x W float64 occluded fractions, background 0. ``edge``: a ray point
    off screen hides nothing (``"open"``) or is tested against the tangent plane of the
    nearest edge pixel (``"clamp"``: the surface at the edge goes on)."""
    h, w = mask.shape
    P = np.asarray(P, np.float64)
    N = np.asarray(N, np.float64)
    # each pixel's tangent plane n . x = c, gathered as one 4-float row
    plane = np.zeros((h * w, 4), np.float32)
    plane[:, :3] = N.reshape(-1, 3)
    with np.errstate(invalid="ignore"):
        c = (P * N).sum(-1).ravel()
    plane[:, 3] = np.where(mask.ravel(), c, np.nan)
    zb = None if zback is None else np.asarray(zback, np.float32).ravel()
    idx = np.flatnonzero(mask.ravel())
    rng = np.random.default_rng(seed)
    phase = rng.random(len(idx))
    base = rng.bit_generator.state  # every chunk's strata jitter is the same draw
    keys = [float(t) for t in thicknesses] + (["back"] if zb is not None else [])
    out = {k: np.zeros(h * w) for k in keys}
    ts = ((np.arange(steps) + 0.5) / steps * ray_len).astype(np.float32)
    for c0 in range(0, len(idx), CHUNK):
        sel = idx[c0:c0 + CHUNK]
        p, n = P.reshape(-1, 3)[sel], N.reshape(-1, 3)[sel]
        rng.bit_generator.state = base
        dirs = _cosine_rays(n, rays, rng, phase[c0:c0 + CHUNK]).astype(np.float32)
        o = (p + n * 1e-3).astype(np.float32)[:, None]  # off the surface by 1e-3 (the truth's own)
        # a ray hits at thickness T when some point is behind a surface by less than T: so
        # keep each ray's smallest such gap and compare it with every T at the end
        mingap = np.full(dirs.shape[:2], np.inf, np.float32)
        back_hit = np.zeros(dirs.shape[:2], bool)
        for t in ts:
            q = o + dirs * t
            qx, qy, qz = q[..., 0], q[..., 1], q[..., 2]
            front = qz > 1e-6
            inv = focal / np.where(front, qz, 1.0)
            xs = np.floor(qx * inv + w / 2)
            ys = np.floor(qy * inv + h / 2)
            on = front & ((edge == "clamp") | ((xs >= 0) & (xs < w) & (ys >= 0) & (ys < h)))
            flat = (np.clip(ys, 0, h - 1) * w + np.clip(xs, 0, w - 1)).astype(np.intp)
            g = plane[flat]
            with np.errstate(divide="ignore", invalid="ignore"):
                # depth of the eye ray through q on the tangent plane: z = c qz / (q . n)
                zf = g[..., 3] * qz / (qx * g[..., 0] + qy * g[..., 1] + qz * g[..., 2])
            gap = qz - zf
            near = on & (gap > 1e-3)  # behind the surface seen there (NaN: background)
            np.minimum(mingap, np.where(near, gap, np.inf), out=mingap)
            if zb is not None:
                back_hit |= near & (qz < zb[flat])
        for k in keys:
            out[k][sel] = (back_hit if k == "back" else mingap < k).mean(1)
    return {k: v.reshape(h, w) for k, v in out.items()}


def screen_traced_ao(sc, thickness: float, rays: int = 256, steps: int = 24, back: bool = False,
                     seed: int = 0, ray_len: float | None = None) -> np.ndarray:
    """AO (1 = open) of each pixel of analytic scene ``sc`` with rays marched in screen space
    (see the module docstring); H x W, background 1. ``ray_len`` defaults to 1."""
    ray_len = 1.0 if ray_len is None else ray_len
    h = sc.position.shape[0]
    f = (h / 2) / math.tan(math.radians(sc.fov_y) / 2)  # the scenes' pinhole (gbuffer.render)
    r = march(sc.position, sc.normal, sc.valid, f, ray_len, [] if back else [thickness],
              rays=rays, steps=steps, seed=seed,
              zback=sc.back_position[..., 2] if back else None)
    return 1.0 - r["back" if back else float(thickness)]


def _analytic(a) -> dict:
    from gpgpu_fx.quality import correlation, rmse
    from gpgpu_fx.scenes import gbuffer

    RAY_LEN = 1.0
    print(f"screen-space ray-marched AO vs ray-traced AO, the four classic analytic scenes "
          f"(160x120, rays of length 1), {a.rays} rays x {a.steps} steps (RMSE / correlation)")
    res = {}
    for sc in gbuffer.all_scenes(160, 120):
        truth = gbuffer.trace_ao(sc, RAY_LEN, spp=256, seed=11)
        if a.scenes and sc.name not in a.scenes:
            continue
        m = sc.valid
        h = sc.position.shape[0]
        f = (h / 2) / math.tan(math.radians(sc.fov_y) / 2)
        occ = march(sc.position, sc.normal, m, f, RAY_LEN, a.thickness or THICKNESS,
                    rays=a.rays, steps=a.steps, zback=sc.back_position[..., 2])
        row = {("inf" if k == math.inf else str(k)): dict(rmse=rmse(1 - v, truth, m),
                                                           correlation=correlation(1 - v, truth, m))
               for k, v in occ.items()}
        res[sc.name] = row
        print(f"  {sc.name:7s} " + "  ".join(
            f"{'back faces' if k == 'back' else 'T=' + k} {v['rmse']:.3f}/{v['correlation']:.3f}"
            for k, v in row.items()), flush=True)
    return res


def _random(a) -> dict:
    """The ceiling on the random analytic validation set (gpgpu_fx.scenes.random_scenes),
    with the back faces as well as each thickness."""
    from gpgpu_fx.quality import correlation, rmse
    from gpgpu_fx.scenes import random_scenes

    print(f"screen-space ray-marched AO vs ray-traced AO, random validation scenes, {a.rays} rays x "
          f"{a.steps} steps (correlation / RMSE; best thickness in units of the object size)")
    res = {}
    for c in random_scenes.validation_set():
        sc, m = c.scene, c.mask
        f = (sc.position.shape[0] / 2) / math.tan(math.radians(sc.fov_y) / 2)
        thick = [t * c.size for t in (a.thickness or (0.1, 0.25, 0.5, 1.0, 2.0))] + [math.inf]
        occ = march(sc.position, sc.normal, m, f, c.ray_len, thick, rays=a.rays, steps=a.steps,
                    zback=sc.back_position[..., 2])
        per = {}
        for k, v in occ.items():
            key = k if k == "back" else ("inf" if k == math.inf else f"{k / c.size:g}")
            per[key] = dict(correlation=round(correlation(1 - v, c.truth, m), 4),
                            rmse=round(rmse(1 - v, c.truth, m), 4))
        best = max((k for k in per if k != "back"), key=lambda k: per[k]["correlation"])
        res[c.name] = dict(ray_ratio=round(c.ray_ratio, 3), rays=a.rays, steps=a.steps,
                           thickness=per, best_thickness=best,
                           correlation=per[best]["correlation"], rmse=per[best]["rmse"])
        print(f"  {c.name:24s} ray/size {c.ray_ratio:4.2f}  ceiling {per[best]['correlation']:.3f} "
              f"(T = {best} x size, RMSE {per[best]['rmse']:.3f}); back faces "
              f"{per['back']['correlation']:.3f}/{per['back']['rmse']:.3f}", flush=True)
    return res


def _cycles_files(given) -> list[Path]:
    from gpgpu_fx.scenes import cycles

    if given:
        return [Path(p) for p in given]
    return cycles.find(*cycles.default_folders())


def _cycles(a) -> dict:
    from gpgpu_fx.quality import correlation, rmse
    from gpgpu_fx.scenes import cycles

    files = _cycles_files(a.cycles)
    if not files:
        sys.exit("ssao_ceiling: no Cycles G-buffers found; render some with "
                 "benchmarks/cycles_scenes.py or name files after --cycles")
    thick = a.thickness or CYCLES_THICKNESS
    print(f"screen-space ray-marched AO vs Cycles' AO pass, full resolution, {a.rays} rays x "
          f"{a.steps} steps (correlation / RMSE per thickness)")
    res = {}
    for path in files:
        g = cycles.load(path)
        t0 = time.perf_counter()
        occ = march(g.view_position(), g.view_normal(), g.mask, g.focal_px, g.ao_distance, thick,
                    rays=a.rays, steps=a.steps, edge=a.edge)
        per = {}
        for k, v in occ.items():
            ao = 1.0 - v
            per["inf" if k == math.inf else f"{k:g}"] = dict(
                correlation=round(correlation(ao, g.ao, g.mask), 4), rmse=round(rmse(ao, g.ao, g.mask), 4))
        best = max(per, key=lambda k: per[k]["correlation"])
        res[g.name] = dict(file=str(path.name), folder=str(path.parent), resolution=list(g.shape[::-1]),
                           ao_distance=g.ao_distance, rays=a.rays, steps=a.steps,
                           thickness=per, best_thickness=best,
                           correlation=per[best]["correlation"], rmse=per[best]["rmse"],
                           seconds=round(time.perf_counter() - t0, 1))
        print(f"  {g.name:22s} ceiling {per[best]['correlation']:.3f} (T = {best}, RMSE "
              f"{per[best]['rmse']:.3f}); " + "  ".join(
                  f"T={k} {v['correlation']:.3f}/{v['rmse']:.3f}" for k, v in per.items())
              + f"  [{res[g.name]['seconds']:.0f} s]", flush=True)
        if a.json:
            _merge(a.json, "cycles" if a.edge == "open" else f"cycles_edge_{a.edge}", {g.name: res[g.name]})
    return res


def _merge(path: Path, section: str, rows: dict) -> None:
    """Merge ``rows`` into ``section`` of the JSON file (written through a temporary name)."""
    data = json.loads(path.read_text()) if path.is_file() else {}
    data.setdefault(section, {}).update(rows)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    tmp.replace(path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rays", type=int, default=256, help="rays per pixel (a square; 256)")
    ap.add_argument("--steps", type=int, default=24, help="points per ray (24)")
    ap.add_argument("--thickness", type=float, nargs="*", default=None,
                    help="object thicknesses to try, world units (analytic: 0.25 0.5 1 inf, "
                         "the scenes' boxes are 0.7-1.2 deep; Cycles: 0.025 0.05 0.1 0.25 0.5 1 2 inf)")
    ap.add_argument("--scenes", nargs="*", default=None, help="analytic scene names (default all)")
    ap.add_argument("--cycles", nargs="*", default=None, metavar="FILE",
                    help="Cycles G-buffers instead of the analytic scenes (none named: all found)")
    ap.add_argument("--json", type=Path, default=None,
                    help="merge the figures into this JSON file (--cycles default: "
                         "benchmarks/data/ceilings.json)")
    ap.add_argument("--edge", choices=("open", "clamp"), default="open",
                    help="a ray point off screen hides nothing (open, the ceiling the calibration "
                         "reads) or meets the nearest edge pixel's tangent plane (clamp; --cycles "
                         "merges it into the JSON's cycles_edge_clamp section)")
    ap.add_argument("--random", action="store_true",
                    help="the random analytic validation scenes instead (thicknesses in units of "
                         "each scene's object size)")
    a = ap.parse_args()
    if a.random:
        res = _random(a)
        if a.json:
            _merge(a.json, "random", res)
    elif a.cycles is not None:
        if a.json is None:
            a.json = ROOT / "benchmarks" / "data" / "ceilings.json"
        _cycles(a)
    else:
        res = _analytic(a)
        if a.json:
            _merge(a.json, "analytic", res)


if __name__ == "__main__":
    main()
