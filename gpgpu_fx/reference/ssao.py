"""numpy reference for :func:`gpgpu_fx.ssao`: the same algorithm written plainly as array
code, in float32 where the kernel is, with exact library functions where the kernel uses
polynomials (angles, the slice direction). Plain numpy: its own camera fit, no OpenCL, no
import of the effect. Slow; used by the tests and the benchmark.

The fitted internals (:class:`gpgpu_fx.effects.ssao.Tuning`) come in as ``params``, a dict
of the same field names, so the reference checks the algorithm, not the calibration.
"""

from __future__ import annotations

import math

import numpy as np

from .._ssao_shared import DEPTH_SIGMA, FAR_DEFAULT, LANES, MAX_LEVELS, MIP_Q, SECTORS, SOLID

f32 = np.float32
PARAMS = dict(intensity=1.0, scale=0.0, bias=0.0, contrast=0.0, radius_mult=1.0, spacing=0.0,
              thick_k=2.0, thick_min=0.05, flat_radius=4.0, thick_max=0.5, chord_k=2.0,
              chord_radius=2.0, link=0.0, max_radius=0.5,
              far=FAR_DEFAULT,
              mips=True)


def _bg(z, far):
    with np.errstate(invalid="ignore"):
        return ~((z > 0) & (z <= far))


# -- camera ------------------------------------------------------------------------------
def camera(position, depth, far: float = FAR_DEFAULT, fov_y: float | None = None) -> dict:
    """The camera: ``fx, fy, cx, cy`` and ``rot, trans`` (input space to the canonical view
    space, x right, y down, +z forward), fitted in double precision.

    View space (no depth): the majority sign of z, then least-squares lines of the column
    against X/|Z| and the row against Y/|Z|, whose slopes' signs are the x and y flips.
    World space: the focal length from pixel pairs (``|dP|^2 - dz^2 = |d(z u), d(z v)|^2 /
    f^2``) and the orthogonal Procrustes fit (Kabsch) to the view points of the depth,
    reflected for a left-handed world when that fits clearly better.
    """
    p = np.asarray(position, np.float64)[..., :3]
    h, w = p.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w]
    if depth is None:
        with np.errstate(invalid="ignore"):
            fin = np.isfinite(p).all(-1) & ~_bg(np.abs(p[..., 2]), far)
        neg = fin & (p[..., 2] < 0)
        sz = -1.0 if neg.sum() > (fin & ~neg).sum() else 1.0
        v = fin & ((p[..., 2] < 0) == (sz < 0))
        if v.sum() < 8:
            raise ValueError("too few foreground pixels")
        zz = sz * p[..., 2][v]
        fit = []
        for axis, coord in ((0, xx), (1, yy)):
            t = p[..., axis][v] / zz
            c = coord[v] + 0.5
            k = float(np.cov(t, c, bias=True)[0, 1] / np.var(t))
            fit.append((abs(k), float(c.mean() - k * t.mean()), math.copysign(1.0, k)))
        (fx, cx, sx), (fy, cy, sy) = fit
        if fov_y is not None:
            fx = fy = (h / 2) / math.tan(math.radians(fov_y) / 2)
            cx, cy = w / 2, h / 2
        return dict(fx=fx, fy=fy, cx=cx, cy=cy, rot=np.diag([sx, sy, sz]), trans=np.zeros(3))
    d = np.asarray(depth, np.float64)
    v = ~_bg(d, far) & np.isfinite(p).all(-1)
    ys, xs = np.nonzero(v)
    if fov_y is not None:
        f = (h / 2) / math.tan(math.radians(fov_y) / 2)
    else:
        rng = np.random.default_rng(0)
        a, b = rng.integers(0, ys.size, 8000), rng.integers(0, ys.size, 8000)
        P, z = p[ys, xs], d[ys, xs]
        su, sv = z * (xs + 0.5 - w / 2), z * (ys + 0.5 - h / 2)
        num = ((P[a] - P[b]) ** 2).sum(1) - (z[a] - z[b]) ** 2
        den = (su[a] - su[b]) ** 2 + (sv[a] - sv[b]) ** 2
        f = 1.0 / math.sqrt((num * den).sum() / (den * den).sum())
    z = d[ys, xs]
    V = np.stack([z * (xs + 0.5 - w / 2) / f, z * (ys + 0.5 - h / 2) / f, z], -1)
    P = p[ys, xs]
    cs, cd = P.mean(0), V.mean(0)
    best = None
    for refl in (1.0, -1.0):
        D = np.diag([1.0, 1.0, refl])
        U, _, Vt = np.linalg.svd(((P - cs) @ D).T @ (V - cd))
        rot = Vt.T @ np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0]) @ U.T @ D
        res = float((((P - cs) @ rot.T - (V - cd)) ** 2).sum())
        if best is None or res < best[0] * (1 - 1e-6) - 1e-12:
            best = (res, rot)
    rot = best[1]
    return dict(fx=f, fy=f, cx=w / 2, cy=h / 2, rot=rot, trans=cd - rot @ cs)


def _half(cam: dict) -> dict:
    """The half-resolution level's camera (low-res pixel i on full-res pixel 2i)."""
    return dict(cam, fx=cam["fx"] / 2, fy=cam["fy"] / 2, cx=cam["cx"] / 2 + 0.25, cy=cam["cy"] / 2 + 0.25)


# -- G-buffer levels ---------------------------------------------------------------------
def view_depth(position, depth, cam: dict, far: float, step: int = 1) -> np.ndarray:
    """View depth of every ``step``-th pixel (0 = background), as ssao_prep."""
    if depth is not None:
        z = np.asarray(depth, np.float32)[::step, ::step]
        return np.where(_bg(z, far), f32(0), z).astype(np.float32)
    p = np.asarray(position, np.float32)[::step, ::step, :3]
    r = cam["rot"].astype(np.float32)
    z = p[..., 0] * r[2, 0] + p[..., 1] * r[2, 1] + p[..., 2] * r[2, 2] + f32(cam["trans"][2])
    with np.errstate(invalid="ignore"):
        bg = _bg(z, far) | ~np.isfinite(p[..., :2]).all(-1)
    return np.where(bg, f32(0), z).astype(np.float32)


def view_normals(normal, cam: dict, step: int = 1) -> np.ndarray:
    """Unit view-space normals of every ``step``-th pixel (zero where unusable)."""
    n = np.asarray(normal, np.float32)[::step, ::step, :3].astype(np.float64) @ cam["rot"].T
    nn = (n * n).sum(-1)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        ok = (nn > 1e-12) & (nn < 1e30)
        return np.where(ok[..., None], n / np.sqrt(nn)[..., None], 0.0).astype(np.float32)


def curvature_thickness(z, n, cam: dict, k: float, tmin: float, flat: float, tmax: float,
                        chord_k: float, chord_radius: float) -> np.ndarray:
    """Thickness from curvature, at least ``tmin``. Where both principal curvatures are
    positive with radii below ``chord_radius`` (a doubly convex surface): ``chord_k`` n.V
    / kappa_V, the chord of the osculating circle of the surface's section through the
    view ray, kappa_V = t.S t / t.t the normal curvature along the view vector's tangent
    projection t = V - (n.V) n. The shape operator S is seen through differences along x
    and y (central where both neighbours lie on the same surface, within 14 degrees of the
    tangent plane; one-sided where one does), t = a dPx + b dPy by least squares, the
    principal curvatures are the eigenvalues of G^-1 II (first and symmetrised second
    fundamental forms of those differences). Elsewhere (planks, posts, walls) ``k`` / the
    largest normal change per unit length towards a neighbour on the same surface;
    ``tmax`` where its radius of curvature is ``flat`` or more."""
    h, w = z.shape
    ys, xs = np.mgrid[0:h, 0:w]
    zz = z.astype(np.float64)
    nn = n.astype(np.float64)
    P = np.stack([zz * (xs + 0.5 - cam["cx"]) / cam["fx"], zz * (ys + 0.5 - cam["cy"]) / cam["fy"], zz], -1)
    have_n = (n != 0).any(-1)
    k2 = np.zeros((h, w))
    diffs = []
    for axis in ((0, 1), (1, 0)):
        dP = np.zeros((h, w, 3))
        dn = np.zeros((h, w, 3))
        any_ok = np.zeros((h, w), bool)
        for sg in (1, -1):
            qy, qx = ys + sg * axis[0], xs + sg * axis[1]
            inside = (qy >= 0) & (qy < h) & (qx >= 0) & (qx < w)
            qy, qx = np.clip(qy, 0, h - 1), np.clip(qx, 0, w - 1)
            d = P[qy, qx] - P
            l2 = (d * d).sum(-1)
            pn = (d * nn).sum(-1)
            ok = inside & (z > 0) & have_n & (z[qy, qx] > 0) & have_n[qy, qx] & (l2 > 0) & (pn * pn < 0.0625 * l2)
            e = nn[qy, qx] - nn
            c2 = (e * e).sum(-1) / np.maximum(l2, 1e-30)
            k2 = np.where(ok & (c2 > k2), c2, k2)
            dP += np.where(ok[..., None], sg * d, 0.0)
            dn += np.where(ok[..., None], sg * e, 0.0)
            any_ok |= ok
        diffs.append((dP, dn, any_ok))
    (ax, cx_, okx), (ay, cy_, oky) = diffs
    V = -P / np.sqrt(np.maximum((P * P).sum(-1), 1e-30))[..., None]
    nv = np.maximum((nn * V).sum(-1), 0.0)
    t = V - nv[..., None] * nn
    tt = (t * t).sum(-1)
    gxx, gyy, gxy = (ax * ax).sum(-1), (ay * ay).sum(-1), (ax * ay).sum(-1)
    tx, ty = (ax * t).sum(-1), (ay * t).sum(-1)
    sx, sy = (cx_ * t).sum(-1), (cy_ * t).sum(-1)
    bxx, byy = (cx_ * ax).sum(-1), (cy_ * ay).sum(-1)
    bxy = 0.5 * ((cy_ * ax).sum(-1) + (cx_ * ay).sum(-1))
    det = gxx * gyy - gxy * gxy
    both = okx & oky & (det > 1e-4 * gxx * gyy)
    with np.errstate(divide="ignore", invalid="ignore"):
        idet = 1.0 / np.where(both, det, 1.0)
        kt = ((gyy * tx - gxy * ty) * sx + (gxx * ty - gxy * tx) * sy) * idet / np.maximum(tt, 1e-30)
        hm = 0.5 * (gyy * bxx - 2.0 * gxy * bxy + gxx * byy) * idet
        kg = (bxx * byy - bxy * bxy) * idet
        kmin = hm - np.sqrt(np.maximum(hm * hm - kg, 0.0))
        kap = np.where(tt > 1e-6, kt, hm)
        # a doubly convex surface bends by at least kmin towards every neighbour: the chord
        # is only looked for where the largest normal change is at least half 1 / chord_radius
        pre = k2 * (4.0 * chord_radius * chord_radius) > 1.0
        chord = pre & both & (kmin * chord_radius > 1.0) & (kap * chord_radius > 1.0)
        t_c = chord_k * nv / np.where(chord, kap, 1.0)
        t_o = k / np.sqrt(np.where(k2 > 0, k2, 1.0))
    t_o = np.where((k2 > 0) & (k2 * flat * flat > 1.0), t_o, tmax)
    return np.maximum(np.where(chord, t_c, t_o), tmin).astype(np.float32)


def back_thickness(back, z, cam: dict, far: float, step: int = 1) -> np.ndarray:
    """Distance from the front to the nearest back face along the view (SOLID if none)."""
    zb = view_depth(back, None, cam, far, step)
    with np.errstate(invalid="ignore"):
        ok = (zb > 0) & (zb > z)
    return np.where(ok, np.minimum(zb - z, SOLID), SOLID).astype(np.float32)


def depth_levels(w: int, h: int, max_offset_px: float) -> list[tuple[int, int]]:
    """(width, height) of the decimated depth levels for screen radii up to the offset."""
    n = sum(max_offset_px >= 2 ** (MIP_Q + k) for k in range(1, MAX_LEVELS + 1))
    return [(-(-w // 2 ** lv), -(-h // 2 ** lv)) for lv in range(n + 1)]


# -- the estimator -------------------------------------------------------------------------
def ign(x, y):
    """Interleaved gradient noise (Jimenez 2014) in float32."""
    r = (f32(0.06711056) * x + f32(0.00583715) * y).astype(np.float32)
    r = (f32(52.9829189) * (r - np.floor(r))).astype(np.float32)
    return (r - np.floor(r)).astype(np.float32)


def slice_noise(xs, ys, seed_xy: tuple[float, float]):
    """A pixel's two noise values (float32): r1 the slice angle's, r2 the step jitter's. r2 is
    IGN with the weights transposed: IGN at a shifted pixel is r1 plus a near constant."""
    gx, gy = xs + f32(seed_xy[0]), f32(seed_xy[1]) + ys
    return ign(gx, gy), ign(gy + f32(5.588238), gx + f32(5.588238))


def occlusion(z, t_buf, n, cam: dict, radius: float, steps: int, prm: dict, max_px: float,
              nlev: int, seed_xy: tuple[float, float], intensity: float, scale: float,
              bias: float, link_tmax: float = SOLID) -> np.ndarray:
    """AO of one level (see ``clkernels/ssao.cl``): one slice per pixel, both sides marched
    in ``steps`` steps (a step past the image's edge meets the plane of the edge pixel it
    is clamped to, carried on), each sample a slab of thickness T behind it, cut to the ray
    length, consecutive points on one surface linked, the slabs and links united in
    equal-weight sector masks; 1 = open."""
    h, w = z.shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    fg = (z > 0) & (n != 0).any(-1)
    zz = np.where(fg, z, f32(1)).astype(np.float64)
    fx, fy, cx, cy = cam["fx"], cam["fy"], cam["cx"], cam["cy"]
    p = np.stack([zz * (xs + 0.5 - cx) / fx, zz * (ys + 0.5 - cy) / fy, zz], -1)
    V = -p / np.linalg.norm(p, axis=-1, keepdims=True)
    nn = n.astype(np.float64)
    nv = np.maximum((nn * V).sum(-1), 0.0)
    r1, r2 = slice_noise(xs, ys, seed_xy)
    r2 = r2.astype(np.float64)
    phi = np.pi * r1.astype(np.float64)
    sdx, sdy = np.cos(phi), np.sin(phi)
    e = np.stack([sdx / fx, sdy / fy, np.zeros_like(sdx)], -1)
    o = e - (e * V).sum(-1, keepdims=True) * V
    on = np.linalg.norm(o, axis=-1, keepdims=True)
    o = o / on
    a = np.cross(e, V) / on  # the slice plane's unit axis
    na = (nn * a).sum(-1)
    npj = nn - na[..., None] * a  # the normal projected into the plane
    gam = np.arctan2((npj * o).sum(-1), (npj * V).sum(-1))  # its angle from V on the + side
    L = np.linalg.norm(npj, axis=-1)
    tv = a - na[..., None] * nn  # moves a point along the tangent plane, across the slice
    ta = np.maximum((tv * a).sum(-1), 1e-30)
    radx = np.minimum(radius * prm["radius_mult"] * fx / zz, max_px)
    rady = np.minimum(radius * prm["radius_mult"] * fy / zz, max_px)
    # one depth level for every LANES pixels of a row: the largest foreground radius's
    rm = np.where(fg, np.maximum(radx, rady), 0.0)
    pad = -w % LANES
    grp = np.pad(rm, ((0, 0), (0, pad)), mode="edge").reshape(h, -1, LANES).max(-1)
    grp = np.repeat(grp, LANES, axis=1)[:, :w]
    with np.errstate(divide="ignore"):
        lev = np.clip(np.floor(np.log2(np.where(grp > 0, grp, 1.0))).astype(int) - MIP_Q, 0, nlev)
    levels = [z[::2 ** k, ::2 ** k] for k in range(nlev + 1)]
    tlev = [t_buf[::2 ** k, ::2 ** k] for k in range(nlev + 1)]

    def w_of(th, g):
        """The cosine-weighted weight from V to angle th on side g (GTAO's arc)."""
        return 0.5 * (nv * np.sin(th) ** 2 + g * L * np.sin(gam) * (th - np.sin(th) * np.cos(th)))

    # for linking: each pixel's level grid step, and its own point of that grid (clamped:
    # the rounding may put it one past the level's last)
    lstep = (2.0 ** lev).astype(np.float32)
    lsize = np.array([lv.shape for lv in levels])[lev]
    px0 = np.minimum(np.floor(xs / lstep + 0.5), lsize[..., 1] - 1).astype(np.float32)
    py0 = np.minimum(np.floor(ys / lstep + 0.5), lsize[..., 0] - 1).astype(np.float32)
    def grid_point(t, k):
        """A step's point of level k's grid (gxu, gyu) and that point clamped to the level."""
        s = 2.0 ** k
        lh, lw = levels[k].shape
        gxu = np.floor((xs + t * radx * sdx) / s + 0.5)
        gyu = np.floor((ys + t * rady * sdy) / s + 0.5)
        return gxu, gyu, np.clip(gxu, 0, lw - 1), np.clip(gyu, 0, lh - 1)

    vis = np.zeros((h, w))
    opn = np.zeros((h, w))
    for g in (1.0, -1.0):
        tht = np.clip(np.pi / 2 + g * gam, 0.0, np.pi)  # the tangent line's angle from V
        wt = w_of(tht, g)
        mask = np.zeros((h, w), np.uint64)
        # the previous point of this side for linking, first the pixel itself (at the
        # tangent line)
        link = np.float32(prm["link"])
        pok = fg.copy()
        pbl = np.full((h, w), SECTORS, np.uint64)
        pqz, pte, pgx, pgy = z.astype(np.float32), t_buf.astype(np.float32), px0, py0
        poff = np.zeros((h, w), bool)
        # the plane a side carries on past the image's edge: the view normal of the edge
        # pixel its last step is clamped to (a step that leaves the image stays out)
        ul = (steps - 1 + r2) / steps
        tl_ = g * ul * ((1 - prm["spacing"]) + prm["spacing"] * ul)
        en = np.zeros((h, w, 3))
        for k in range(nlev + 1):
            s = 2 ** k
            _, _, ex, ey = grid_point(tl_, k)
            en = np.where((lev == k)[..., None], n[ey.astype(int) * s, ex.astype(int) * s], en)
        for j in range(steps):
            u = (j + r2) / steps
            t = g * u * ((1 - prm["spacing"]) + prm["spacing"] * u)
            qz = np.zeros((h, w), np.float32)
            tq = np.zeros((h, w), np.float32)
            gxq, gyq = np.zeros((h, w)), np.zeros((h, w))  # the point's grid coordinates
            gcx, gcy = np.zeros((h, w)), np.zeros((h, w))  # clamped to the image
            off = np.zeros((h, w), bool)
            for k in range(nlev + 1):
                at = lev == k
                if not at.any():
                    continue
                s = 2.0 ** k
                gxu, gyu, gx, gy = grid_point(t, k)
                qx, qy = gx.astype(int), gy.astype(int)
                qk = levels[k][qy, qx].astype(np.float64)
                # a step past the image's edge: the plane through the edge pixel it is
                # clamped to, with the side's edge normal, carried on and met by the eye ray
                # through the step's own pixel (open where it is not)
                ok_ = (gxu != gx) | (gyu != gy)
                num = (en[..., 0] * (gx * s + 0.5 - cx) / fx + en[..., 1] * (gy * s + 0.5 - cy) / fy
                       + en[..., 2])
                den = (en[..., 0] * (gxu * s + 0.5 - cx) / fx + en[..., 1] * (gyu * s + 0.5 - cy) / fy
                       + en[..., 2])
                with np.errstate(divide="ignore", invalid="ignore"):
                    ze = qk * num / np.where(den != 0, den, 1.0)
                hit = (qk > 0) & (num * den > 0) & (ze > 0) & (ze < 1e30)
                qk = np.where(ok_, np.where(hit, ze, 0.0), qk)
                qz = np.where(at, qk.astype(np.float32), qz)
                tq = np.where(at, tlev[k][qy, qx], tq)
                gxq = np.where(at, np.where(ok_, gxu, gx) * s, gxq)
                gyq = np.where(at, np.where(ok_, gyu, gy) * s, gyq)
                gcx, gcy = np.where(at, gx * s, gcx), np.where(at, gy * s, gcy)
                off = np.where(at, ok_, off)
            # d = q - p as (qz - z) uq + z (uq - up): exact zero on the pixel itself
            dz = qz.astype(np.float64) - zz
            d = np.stack([dz * (gxq + 0.5 - cx) / fx + zz * (gxq - xs) / fx,
                          dz * (gyq + 0.5 - cy) / fy + zz * (gyq - ys) / fy, dz], -1)
            l2 = (d * d).sum(-1)
            d2 = d - tv * ((d * a).sum(-1) / ta)[..., None]  # into the plane, along the tangent plane
            dv = (d2 * V).sum(-1)
            sx = g * (d2 * o).sum(-1)
            q2 = dv * dv + sx * sx
            ok = (qz > 0) & (q2 > 0.25 * l2) & (sx > 0) & fg
            if bias:
                dn = (d * nn).sum(-1)
                ok &= dn * np.abs(dn) > np.sign(bias) * bias * bias * q2
            te = tq / (1 + scale / radius * np.sqrt(q2)) if scale else tq.astype(np.float64)
            # the slab q - s V, s in [0, T], within the ray length of p
            with np.errstate(invalid="ignore"):
                sr = np.sqrt(np.maximum(radius * radius - sx * sx, 0.0))
            s0, s1 = np.maximum(dv - sr, 0.0), np.minimum(dv + sr, te)
            ok &= (radius * radius - sx * sx > 0) & (s1 > s0)
            thf = np.minimum(np.arctan2(sx, dv - s0), tht)
            thb = np.minimum(np.arctan2(sx, dv - s1), tht)
            with np.errstate(divide="ignore", invalid="ignore"):
                iw = np.where(wt > 0, SECTORS / np.where(wt > 0, wt, 1.0), 0.0)
            bl = np.floor(np.clip(w_of(thf, g) * iw, 0, SECTORS) + 0.5).astype(np.uint64)
            bh = np.floor(np.clip(w_of(thb, g) * iw, 0, SECTORS) + 0.5).astype(np.uint64)
            one = np.uint64(1)
            bits = ((one << bh) - one) & ~((one << bl) - one)
            mask |= np.where(ok, bits, np.uint64(0))
            if link > 0:
                # linked: the depth at the screen midpoint of two consecutive points within
                # link x their larger thickness of the line joining them (the harmonic mean
                # of their depths), so one surface that also hides what lies between them
                te32 = te.astype(np.float32)
                gxl, gyl = (gcx / lstep).astype(np.float32), (gcy / lstep).astype(np.float32)
                tl = link * np.minimum(np.maximum(te32, pte), np.float32(link_tmax))
                lk = ok & pok
                mx = np.floor(np.float32(0.5) * (gxl + pgx) + np.float32(0.5)).astype(int)
                my = np.floor(np.float32(0.5) * (gyl + pgy) + np.float32(0.5)).astype(int)
                mz = np.zeros((h, w), np.float32)
                for k in range(nlev + 1):
                    at = lk & (lev == k)
                    if at.any():
                        mz[at] = levels[k][my[at], mx[at]]
                qs = qz + pqz
                # two points on the edge's plane carried on are one surface
                lk &= (off & poff) | (np.abs(mz * qs - np.float32(2) * qz * pqz) <= tl * qs)
                lo_, hi_ = np.minimum(bl, pbl), np.maximum(bl, pbl)  # between the fronts
                mask |= np.where(lk, ((one << hi_) - one) & ~((one << lo_) - one), np.uint64(0))
                pok, pbl, pqz, pte, pgx, pgy, poff = ok, bl, qz, te32, gxl, gyl, off
        set_bits = np.zeros((h, w))
        for b in range(SECTORS):
            set_bits += ((mask >> np.uint64(b)) & np.uint64(1)).astype(np.float64)
        vis += wt * (1 - set_bits / SECTORS)
        opn += wt
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(opn > 0, 1 - vis / np.where(opn > 0, opn, 1.0), 0.0)
    v = np.clip(v * intensity, 0, 1)
    v = v + prm["contrast"] * v * (1 - v)
    return np.where(fg, 1 - v, 1.0).astype(np.float32)


# -- blur and upsampling -------------------------------------------------------------------
def depth_weight(zq, zp, inv_sz=1.0 / DEPTH_SIGMA):
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = (zq - zp) * (f32(inv_sz) / zp)
    wt = f32(1) - t * t
    return np.where((zq > 0) & (wt > 0), wt, f32(0)).astype(np.float32)


def blur(ao, z, radius: int):
    """Separable depth-aware bilateral blur (horizontal then vertical); background 1."""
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
    """Depth-aware upsampling of half-resolution AO (see ssao_upsample); background 1."""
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
    for yy, xx, bw in taps:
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


def noise_offsets(seed: int) -> tuple[float, float]:
    """Pixel offsets of the noise pattern for a seed."""
    s = int(seed) & 0x7FFFFFFF
    return float((s * 7919) % 61), float((s * 104729 + s // 61) % 67)


def ssao(position, normal, *, samples: int = 16, radius: float = 1.0, depth=None,
         fov_y: float | None = None, back_position=None, blur_radius: int = 0,
         half_res: bool = False, seed: int = 0, intensity: float | None = None,
         scale: float | None = None, bias: float | None = None,
         params: dict | None = None) -> np.ndarray:
    """Reference of :func:`gpgpu_fx.ssao` (``blur_radius`` = ``blur``); ``params``: the
    internals (``PARAMS`` field names; missing ones take ``PARAMS``'s)."""
    prm = dict(PARAMS, **(params or {}))
    intensity = prm["intensity"] if intensity is None else intensity
    scale = prm["scale"] if scale is None else scale
    bias = prm["bias"] if bias is None else bias
    position = np.asarray(position, np.float32)
    h, w = position.shape[:2]
    far = prm["far"]
    cam = camera(position, depth, far, fov_y)
    step = 2 if half_res else 1
    lcam = _half(cam) if half_res else cam
    z_full = view_depth(position, depth, cam, far)
    z = view_depth(position, depth, cam, far, step)
    n = view_normals(normal, cam, step)
    if back_position is not None:
        t_buf = back_thickness(back_position, z, cam, far, step)
    else:
        t_buf = curvature_thickness(z, n, lcam, prm["thick_k"], prm["thick_min"] * radius,
                                    prm["flat_radius"] * radius, prm["thick_max"] * radius,
                                    prm["chord_k"], prm["chord_radius"] * radius)
    max_px = prm["max_radius"] * max(h, w) / step
    nlev = len(depth_levels(z.shape[1], z.shape[0], max_px if prm["mips"] else 0.0)) - 1
    # the link's tolerance capped at the flat thickness with an exact one (clkernels/ssao_records.h)
    tmax = prm["thick_max"] * radius if back_position is not None else SOLID
    ao = occlusion(z, t_buf, n, lcam, radius, samples // 2, prm, max_px, nlev, noise_offsets(seed),
                   intensity, scale, bias, tmax)
    if half_res:
        ao = upsample(ao, z, z_full)
    if blur_radius:
        ao = blur(ao, z_full, blur_radius)
    return ao
