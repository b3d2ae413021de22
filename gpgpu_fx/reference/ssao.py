"""numpy reference for :func:`gpgpu_fx.ssao`: the same algorithm (Mendez's SSAO, sample
pattern, back faces, LOD, bilateral blur, half-resolution upsampling), written plainly
as array code, float32 like the kernel. Slow; used by the tests and the benchmark."""

from __future__ import annotations

import numpy as np

from ..effects.ssao import (DEPTH_SIGMA, FAR_DEFAULT, Camera, _background, _iterations,
                            base_directions, random_texture)
from ..effects import ssao as _fx

f32 = np.float32


def camera(position, depth, far: float, fov_y, full_max: bool) -> np.ndarray:
    """The camera record ssao() uses: the device fit (fx.fit_camera_device; checked
    against the host's double-precision fx.fit_camera in the tests), so the reference
    checks the occlusion itself on the same camera."""
    from ..image import DeviceImage

    up = lambda a: DeviceImage.from_numpy(np.ascontiguousarray(a, np.float32), zero_copy=False)  # noqa: E731
    dz = None if depth is None else up(depth)
    img = up(position)
    rec = _fx.fit_camera_device(img.device, img, dz, far, fov_y, full_max).to_numpy()[0]
    _fx.check_camera(rec, depth is not None)
    return rec


def prepare(position, depth, far: float, cam: Camera, step: int = 1) -> np.ndarray:
    """View depth (0 = background), as ssao_prep computes it."""
    if depth is not None:
        z = np.asarray(depth, np.float32)[::step, ::step]
        return np.where(_background(z, far), f32(0), z).astype(np.float32)
    p = np.asarray(position, np.float32)[::step, ::step, :3]
    rot, tr = cam.rot.astype(np.float32), cam.trans.astype(np.float32)
    z = (p[..., 0] * rot[2, 0] + p[..., 1] * rot[2, 1] + p[..., 2] * rot[2, 2] + tr[2]).astype(np.float32)
    with np.errstate(invalid="ignore"):
        bg = _background(z, far) | ~np.isfinite(p[..., :2]).all(-1)
    return np.where(bg, f32(0), z).astype(np.float32)


def normals(normal, cam: Camera, step: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Unit view-space normals and where they are usable (as ssao_main reads them)."""
    n = np.asarray(normal, np.float32)[::step, ::step, :3].astype(np.float64) @ cam.rot.T
    nn = (n * n).sum(-1)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        ok = (nn > 1e-12) & (nn < 1e30)
        n = np.where(ok[..., None], n / np.sqrt(nn)[..., None], 0.0)
    return n.astype(np.float32), ok


def occlusion(z, n, back_z, cam: Camera, radius: float, samples: int, intensity: float,
              scale: float, bias: float, seed: int, max_px: float, lod: bool = False,
              far: float = 1.0, range2: float = 3e38, own_ok=None,
              window: tuple[float, float] = (1.0, 0.0), tangent: bool = False,
              contrast: float = 0.0, radius_power: float = 1.0, slice_: bool = False,
              mips: bool = True) -> np.ndarray:
    """The article's occlusion term summed over its sample pattern (see ssao.cl), out as
    AO (1 = open); ``own_ok``: pixels with a usable normal (others get 1 but still
    occlude); ``mips``: samples read the decimated depth level of the pixel's outermost
    offset."""
    h, w = z.shape
    ys, xs = np.mgrid[0:h, 0:w]
    iters = samples // 4
    top = _iterations(iters, lod)
    with np.errstate(divide="ignore"):
        zinv = np.where(z > 0, f32(1) / z, f32(0)).astype(np.float32)
    radx = np.minimum(f32(radius) * f32(cam.fx) * zinv, f32(max_px))
    rady = np.minimum(f32(radius) * f32(cam.fy) * zinv, f32(max_px))
    ifx, ify = f32(1) / f32(cam.fx), f32(1) / f32(cam.fy)
    p = np.stack([z * (((xs + f32(0.5)) - f32(cam.cx)) * ifx), z * (((ys + f32(0.5)) - f32(cam.cy)) * ify), z], -1)
    rnd = random_texture(seed)[ys & 63, xs & 63]
    dirs, turn = base_directions(top)
    radii = _fx.sample_radii(radius_power)
    rc, rs = f32(np.cos(turn)), f32(np.sin(turn))
    fa, fb = f32(window[0]), f32(window[1])
    sc = f32(scale) / f32(radius)
    it = np.full((h, w), top)
    if lod:
        tz = np.clip(z / f32(far), 0, 1)
        it = np.clip(((f32(1.5) - tz) * f32(iters)).astype(np.int32), 1, top)

    def sample_point(zb, ox, oy):
        """SAMPLE_POINT in ssao.cl: the level's grid point nearest the sample (level 0:
        the nearest pixel), whether it is on screen, its depth and q - p."""
        gx = np.floor((xs.astype(np.float32) + ox) * linv + f32(0.5))
        gy = np.floor((ys.astype(np.float32) + oy) * linv + f32(0.5))
        qx, qy = gx.astype(np.int64), gy.astype(np.int64)
        qz = np.zeros((h, w), np.float32)
        inside = np.zeros((h, w), bool)
        for lv in range(nlev + 1):
            zl = zb[::2 ** lv, ::2 ** lv]
            lh, lw = zl.shape
            at = lev == lv
            inside |= at & (qx >= 0) & (qx < lw) & (qy >= 0) & (qy < lh)
            qz = np.where(at, zl[np.clip(qy, 0, lh - 1), np.clip(qx, 0, lw - 1)], qz)
        fqx, fqy = gx * lstep, gy * lstep
        dz = qz - z
        d0 = dz * ((fqx + f32(0.5) - f32(cam.cx)) * ifx) + z * ((fqx - xs.astype(np.float32)) * ifx)
        d1 = dz * ((fqy + f32(0.5) - f32(cam.cy)) * ify) + z * ((fqy - ys.astype(np.float32)) * ify)
        return inside, qz, d0, d1, dz

    def term(zb, ox, oy):
        inside, qz, d0, d1, d2 = sample_point(zb, ox, oy)
        l2 = d0 * d0 + d1 * d1 + d2 * d2
        ln = np.sqrt(l2)
        num = n[..., 0] * d0 + n[..., 1] * d1 + n[..., 2] * d2 - f32(bias) * ln
        win = np.minimum(np.maximum(fa - l2 * fb, f32(0)), f32(1))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num * win / (ln + l2 * sc)
        return np.where(inside & (qz > 0) & (num > 0) & (l2 < f32(range2)), t, f32(0)).astype(np.float32)

    if slice_:  # the view vector, towards the eye, and n.V (SLICE)
        with np.errstate(divide="ignore", invalid="ignore"):
            pli = f32(1) / np.sqrt(p[..., 0] * p[..., 0] + p[..., 1] * p[..., 1] + p[..., 2] * p[..., 2])
        V = (-p * pli[..., None]).astype(np.float32)
        nv = np.maximum(n[..., 0] * V[..., 0] + n[..., 1] * V[..., 1] + n[..., 2] * V[..., 2], f32(0))

    def slice_cos(zb, ox, oy, a, na, irq2, low, e0, e1, ev, on):
        inside, qz, d0, d1, dz = sample_point(zb, ox, oy)
        l2 = d0 * d0 + d1 * d1 + dz * dz
        da = d0 * a[0] + d1 * a[1] + dz * a[2]
        dn = d0 * n[..., 0] + d1 * n[..., 1] + dz * n[..., 2]
        k = da * irq2
        m2 = l2 - k * (da - f32(2) * dn * na)
        dv = d0 * V[..., 0] + d1 * V[..., 1] + dz * V[..., 2] + nv * na * k
        with np.errstate(divide="ignore", invalid="ignore"):
            sm = np.sqrt(m2)
        side = d0 * e0 + d1 * e1 - ev * (dv - nv * na * k) + k * na * on
        win = np.minimum(np.maximum(fa - l2 * fb, f32(0)), f32(1))
        ok = inside & (qz > 0) & (m2 > f32(0.25) * l2) & (side > 0) & (l2 < f32(range2)) \
            & (dn > f32(bias) * sm)
        with np.errstate(divide="ignore", invalid="ignore"):
            lift = (dv - low * sm) * win / (sm + m2 * sc)
        return np.where(ok, low + lift, low).astype(np.float32)

    def side(ox, oy, ks, kbs):
        """One side of a slice (SIDE_ARC in ssao.cl, each side on its own): its arc and
        its open arc."""
        v0, v1, v2 = V[..., 0], V[..., 1], V[..., 2]
        e0, e1 = ox * ifx, oy * ify
        ev = e0 * v0 + e1 * v1
        aa = e0 * e0 + e1 * e1 - ev * ev
        a = (e1 * v2, -e0 * v2, e0 * v1 - e1 * v0)
        na = n[..., 0] * a[0] + n[..., 1] * a[1] + n[..., 2] * a[2]
        on = e0 * n[..., 0] + e1 * n[..., 1] - ev * nv
        with np.errstate(divide="ignore", invalid="ignore"):
            ra, rq = np.sqrt(aa), f32(1) / np.sqrt(np.maximum(aa - na * na, f32(1e-30)))
            sn = np.minimum(np.maximum(on * rq, f32(-1)), f32(1))
            ls = on / ra
        irq2 = rq * rq

        def horizon(zb, kk):  # the horizon cosine of the sample at radius kk
            return slice_cos(zb, ox * kk, oy * kk, a, na, irq2, -sn, e0, e1, ev, on)

        hc = np.maximum(horizon(z, ks[0]), horizon(z, ks[1]))
        if back_z is not None:
            hc = np.maximum(hc, np.maximum(horizon(back_z, kbs[0]), horizon(back_z, kbs[1])))
        hc = np.minimum(np.maximum(hc, -sn), f32(1))
        arc = f32(0.5) * (nv * (f32(1) - hc * hc) + ls * s_arcf(hc))
        opn = f32(0.5) * (nv * (f32(1) - sn * sn) + ls * s_arcf(-sn))
        return arc.astype(np.float32), opn.astype(np.float32)

    op = np.zeros((h, w), np.float32)
    # the pattern's unit directions to pixel offsets (see ssao_main)
    m00, m01, m10, m11 = radx, np.zeros_like(radx), np.zeros_like(radx), rady
    if tangent:
        n0, n1, n2 = n[..., 0], n[..., 1], n[..., 2]
        sg = np.where(n2 >= 0, f32(1), f32(-1))
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = f32(-1) / (sg + n2)
        tb = n0 * n1 * ta
        t1x, t1y, t1z = f32(1) + sg * n0 * n0 * ta, sg * tb, -sg * n0
        t2x, t2y, t2z = tb, sg + n1 * n1 * ta, -n1
        u, v = p[..., 0] * zinv, p[..., 1] * zinv
        m00, m01 = radx * (t1x - t1z * u), radx * (t2x - t2z * u)
        m10, m11 = rady * (t1y - t1z * v), rady * (t2y - t2z * v)
    # the depth level of each pixel, from its outermost sample offset (see ssao.cl)
    rmax = np.maximum(np.abs(m00) + np.abs(m01), np.abs(m10) + np.abs(m11)) if tangent else \
        np.maximum(radx, rady)
    outer = radii[7] if back_z is not None else radii[3]
    nlev = len(_fx.depth_levels(w, h, _fx.mip_reach(max_px, radius_power, back_z is not None))) - 1 \
        if mips else 0
    e = ((np.asarray(f32(outer) * rmax, np.float32).view(np.int32) >> 23) & 0xFF) - 127 - _fx.MIP_Q
    lev = np.clip(e, 0, nlev)
    lstep = (2.0 ** lev).astype(np.float32)
    linv = (f32(1) / lstep).astype(np.float32)
    ao = np.zeros((h, w), np.float32)
    for j in range(top):
        bx, by = dirs[j]
        dd = f32(2) * (bx * rnd[..., 0] + by * rnd[..., 1])
        ax, ay = bx - dd * rnd[..., 0], by - dd * rnd[..., 1]
        ex, ey = ax * rc - ay * rs, ax * rs + ay * rc
        ax, ay, ex, ey = m00 * ax + m01 * ay, m10 * ax + m11 * ay, m00 * ex + m01 * ey, m10 * ex + m11 * ey
        k = radii
        if slice_:  # two sides of slices (SLICE_SIDES in ssao.cl)
            (s1, o1), (s2, o2) = side(ax, ay, (k[0], k[2]), (k[4], k[6])), side(ex, ey, (k[1], k[3]), (k[5], k[7]))
            ao += np.where(it > j, s1 + s2, f32(0))
            op += np.where(it > j, o1 + o2, f32(0))
            continue
        s = term(z, ax * k[0], ay * k[0]) + term(z, ex * k[1], ey * k[1])
        s = s + term(z, ax * k[2], ay * k[2]) + term(z, ex * k[3], ey * k[3])
        if back_z is not None:
            s = s + term(back_z, ax * k[4], ay * k[4]) + term(back_z, ex * k[5], ey * k[5])
            s = s + term(back_z, ax * k[6], ay * k[6]) + term(back_z, ex * k[7], ey * k[7])
        ao += np.where(it > j, s, f32(0))
    if slice_:  # occlusion 1 - visibility
        with np.errstate(divide="ignore", invalid="ignore"):
            vis = np.where(op > 0, f32(1) - ao / op, f32(0))
        v = np.minimum(np.maximum(vis * f32(intensity), f32(0)), f32(1))
    else:
        count = (it * (8 if back_z is not None else 4)).astype(np.float32)
        v = np.minimum(ao * f32(intensity) / count, f32(1))
    v = v + f32(contrast) * v * (f32(1) - v)
    keep = (z > 0) if own_ok is None else (z > 0) & own_ok
    return np.where(keep, f32(1) - v, f32(1)).astype(np.float32)


def s_arcf(c):
    """F(c) = acos c - c sqrt(1 - c^2) in arithmetic (as s_arcf in ssao.cl)."""
    a = np.abs(c)
    u = f32(1) - a
    r = u * np.sqrt(u) * (f32(1.5708461) + a * (f32(0.355134) + a * (f32(-0.04943463) + f32(0.00911253) * a)))
    return np.where(c < 0, f32(3.14159265) - r, r).astype(np.float32)


def depth_weight(zq, zp, inv_sz=1.0 / DEPTH_SIGMA):
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = (zq - zp) * (f32(inv_sz) / zp)
    wt = f32(1) - t * t
    return np.where((zq > 0) & (wt > 0), wt, f32(0)).astype(np.float32)


def blur(ao, z, radius: int):
    """Separable depth-aware bilateral blur (horizontal then vertical)."""
    h, w = z.shape
    ys, xs = np.mgrid[0:h, 0:w]
    out = ao
    for dx, dy in ((1, 0), (0, 1)):
        s = np.zeros((h, w), np.float32)
        ws = np.zeros((h, w), np.float32)
        for k in range(-radius, radius + 1):
            qx = np.clip(xs + k * dx, 0, w - 1)
            qy = np.clip(ys + k * dy, 0, h - 1)
            kr = f32(k) * (f32(1) / f32(radius + 1))
            wt = (f32(1) - kr * kr) * depth_weight(z[qy, qx], z)
            s += wt * out[qy, qx]
            ws += wt
        with np.errstate(divide="ignore", invalid="ignore"):
            out = np.where(z > 0, s / ws, f32(1)).astype(np.float32)
    return out


def upsample(lo, lz, z):
    """Depth-aware upsampling of half-resolution AO (see ssao_upsample)."""
    h, w = z.shape
    lh, lw = lz.shape
    ys, xs = np.mgrid[0:h, 0:w]
    x0, y0 = xs >> 1, ys >> 1
    x1, y1 = np.minimum(x0 + 1, lw - 1), np.minimum(y0 + 1, lh - 1)
    fx = np.where(xs & 1, f32(0.5), f32(0))
    fy = np.where(ys & 1, f32(0.5), f32(0))
    taps = [(y0, x0, (1 - fx) * (1 - fy)), (y0, x1, fx * (1 - fy)), (y1, x0, (1 - fx) * fy), (y1, x1, fx * fy)]
    s = np.zeros((h, w), np.float32)
    ws = np.zeros((h, w), np.float32)
    best = lo[y0, x0]
    bd = np.full((h, w), np.inf, np.float32)
    for k, (yy, xx, bw) in enumerate(taps):
        zq = lz[yy, xx]
        wt = bw.astype(np.float32) * depth_weight(zq, z)
        s += wt * lo[yy, xx]
        ws += wt
        d = np.where(zq > 0, np.abs(zq - z), np.inf)
        take = d < bd
        best = np.where(take, lo[yy, xx], best)
        bd = np.where(take, d, bd)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(ws > f32(1e-4), s / ws, best)
    return np.where(z > 0, v, f32(1)).astype(np.float32)


def ssao(position, normal, samples=16, radius=1.0, intensity=None, scale=None, bias=None,
         depth=None, fov_y=None, back_position=None, lod=False, far=None, blur_radius=0,
         seed=0, half_res=False, max_radius_px=None, cutoff=None, falloff=None,
         radius_mult=None, pattern=None, contrast=None, radius_power=None,
         estimator=None, mips=True) -> np.ndarray:
    """Reference of :func:`gpgpu_fx.ssao` (same parameters; ``blur_radius`` = ``blur``)."""
    prm = _fx.resolve_params(samples, back_position is not None, radius, intensity, scale, bias,
                             radius_mult, cutoff, falloff, pattern, contrast, radius_power,
                             estimator)
    far_bg = FAR_DEFAULT if far is None else far
    position = np.asarray(position, np.float32)
    h, w = position.shape[:2]
    rec = camera(position, depth, far_bg, fov_y, lod and far is None)
    cam = _fx.camera_from_record(rec)
    z = prepare(position, depth, far_bg, cam)
    lod_far = far_bg if far is not None else float(rec[20])
    step = 2 if half_res else 1
    zl = prepare(position, depth, far_bg, cam, step) if half_res else z
    nl, n_ok = normals(normal, cam, step)
    bz = None
    if back_position is not None:
        bz = prepare(back_position, None, far_bg, cam, step)
    lcam = _fx.camera_from_record(rec, 1) if half_res else cam
    max_px = (max(h, w) / 4 if max_radius_px is None else max_radius_px) / step
    ao = occlusion(zl, nl, bz, lcam, radius * prm["radius_mult"], samples, prm["intensity"],
                   prm["scale"], prm["bias"], seed, max_px, lod, lod_far, prm["range2"], n_ok,
                   prm["window"], prm["tangent"], prm["contrast"], prm["radius_power"],
                   prm["slice"], mips)
    if half_res:
        ao = upsample(ao, zl, z)
    if blur_radius:
        ao = blur(ao, z, blur_radius)
    return ao
