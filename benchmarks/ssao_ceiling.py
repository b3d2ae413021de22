"""The ceiling of screen-space AO on the analytic scenes: how close can any method that
reads only the G-buffer come to ray-traced AO?

    python benchmarks/ssao_ceiling.py [--rays 256] [--steps 24] [--scenes box ...]

For every foreground pixel of the held-out rendering (the one the accuracy bar reads,
160x120) this traces the same cosine-weighted rays as the ground truth (length 1, the
calibration's radius) but against the screen instead of the scene: a ray point is
inside an object when it lies behind the visible surface of the pixel it projects to
and by less than a thickness T (the usual screen-space ray-marching test, e.g. McGuire
and Mara, "Efficient GPU Screen-Space Ray Tracing", JCGT 2014). The surface depth there
is exact, not the pixel's depth: the eye ray through the point meets the pixel's own
tangent plane (all the scenes are planes and boxes, a sphere), so no quantisation
error enters. With ``back``, the thickness is exact too: inside means between the front
and the back face seen at that pixel (the back-face buffer). What is left is what the
screen cannot hold: surfaces hidden behind others and surfaces off screen.

Prints RMSE / correlation against the ray-traced truth per scene and thickness. Costs
3-4 minutes per scene at 256 rays on 2 cores (numpy); ``--rays 64`` for a quick look.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from gpgpu_fx.calibrate import RAY_LEN, holdout
from gpgpu_fx.quality import correlation, rmse


def _cosine_rays(n: np.ndarray, rays: int, seed: int) -> np.ndarray:
    """Stratified cosine-weighted directions about each normal (pixels x rays x 3), the
    tangent frame of Duff et al. (JCGT 2017), each pixel's set turned by its own angle so
    the pattern's bias becomes noise instead of structure."""
    rng = np.random.default_rng(seed)
    s = max(1, int(round(math.sqrt(rays))))
    u1 = ((np.arange(s)[:, None] + rng.random((s, s))) / s).ravel()
    u2 = ((np.arange(s)[None, :] + rng.random((s, s))) / s).ravel()
    phi = 2 * np.pi * (u2[None, :] + rng.random((len(n), 1)))
    r = np.sqrt(u1)[None, :]
    lx, ly, lz = r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u1)[None, :]
    sg = np.where(n[:, 2] >= 0, 1.0, -1.0)
    a = -1.0 / (sg + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t1 = np.stack([1 + sg * n[:, 0] ** 2 * a, sg * b, -sg * n[:, 0]], 1)
    t2 = np.stack([b, sg + n[:, 1] ** 2 * a, -n[:, 1]], 1)
    return t1[:, None] * lx[..., None] + t2[:, None] * ly[..., None] + n[:, None] * lz[..., None]


def screen_traced_ao(sc, thickness: float, rays: int = 256, steps: int = 24, back: bool = False,
                     seed: int = 0) -> np.ndarray:
    """AO (open fraction, 1 = open) of each pixel of scene ``sc`` with rays marched in
    screen space (see the module docstring); H x W, background 1."""
    P, N = sc.position.astype(np.float64), sc.normal.astype(np.float64)
    h, w = P.shape[:2]
    f = (h / 2) / math.tan(math.radians(sc.fov_y) / 2)  # the scenes' pinhole (gbuffer.render)
    zback = sc.back_position[..., 2].astype(np.float64)
    idx = np.flatnonzero(sc.valid.ravel())
    p, n = P.reshape(-1, 3)[idx], N.reshape(-1, 3)[idx]
    dirs = _cosine_rays(n, rays, seed)
    hit = np.zeros((len(idx), dirs.shape[1]), bool)
    for t in (np.arange(steps) + 0.5) / steps * RAY_LEN:
        q = p[:, None] + dirs * t + n[:, None] * 1e-3  # off the surface by 1e-3 (the truth's own)
        qz = q[..., 2]
        front = qz > 1e-6
        zs = np.where(front, qz, 1.0)
        xs = np.floor(q[..., 0] / zs * f + w / 2).astype(int)
        ys = np.floor(q[..., 1] / zs * f + h / 2).astype(int)
        on = front & (xs >= 0) & (xs < w) & (ys >= 0) & (ys < h)
        xs, ys = np.clip(xs, 0, w - 1), np.clip(ys, 0, h - 1)
        sp, sn = P[ys, xs], N[ys, xs]
        eye = q / np.linalg.norm(q, axis=-1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            zf = (sp * sn).sum(-1) / (eye * sn).sum(-1) * eye[..., 2]  # the tangent plane's depth
        zf = np.where(np.isfinite(sp[..., 2]), zf, np.inf)
        behind = qz > zf + 1e-3
        inside = (qz < zback[ys, xs]) if back else (qz - zf < thickness)
        hit |= on & behind & inside
    out = np.ones(h * w)
    out[idx] = 1.0 - hit.mean(1)
    return out.reshape(h, w)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rays", type=int, default=256, help="rays per pixel (a square; 256)")
    ap.add_argument("--steps", type=int, default=24, help="points per ray (24)")
    ap.add_argument("--thickness", type=float, nargs="*", default=[0.25, 0.5, 1.0, math.inf],
                    help="object thicknesses to try, world units (the scenes' boxes are "
                         "0.7-1.2 deep)")
    ap.add_argument("--scenes", nargs="*", default=None, help="scene names (default all)")
    a = ap.parse_args()
    print(f"screen-space ray-marched AO vs ray-traced AO, held-out set, {a.rays} rays x "
          f"{a.steps} steps (RMSE / correlation; bar 0.05 / 0.95)")
    for sc, truth in holdout():
        if a.scenes and sc.name not in a.scenes:
            continue
        m = sc.valid
        cells = []
        for T in a.thickness:
            ao = screen_traced_ao(sc, T, a.rays, a.steps)
            cells.append(f"T={T:g} {rmse(ao, truth, m):.3f}/{correlation(ao, truth, m):.3f}")
        ao = screen_traced_ao(sc, 0.0, a.rays, a.steps, back=True)
        cells.append(f"back faces {rmse(ao, truth, m):.3f}/{correlation(ao, truth, m):.3f}")
        print(f"  {sc.name:7s} " + "  ".join(cells), flush=True)


if __name__ == "__main__":
    main()
