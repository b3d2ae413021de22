"""Procedural noise (gpgpu_fx.Noise) in 2D and 3D: every lattice type, fractal and warp
against the numpy reference; range, seeds, tiling, continuity, isotropy of the simplex
types; the fractal semantics against FastNoise Lite itself; cellular through the
description; the description from Python, TOML and the CLI.

Kernel builds dominate this file's time, so the tests share a few variants: each type has
one fractal per dimension (``CASES``), and the properties that need plain noise take that
variant with ``octaves=1`` (one octave of any fractal is the noise itself, or a fixed
function of it)."""

from __future__ import annotations

import numpy as np
import pytest

import gpgpu_fx
from gpgpu_fx import _noise_tables as T
from gpgpu_fx.effects import procedural as P
from gpgpu_fx.effects.procedural import Noise
from gpgpu_fx.errors import UsageError
from gpgpu_fx.reference import cellular as RC
from gpgpu_fx.reference import procedural as R

TYPES = T.LATTICE_TYPES
# float32 against float64: lattice coordinates up to ~40 units round by < 2^-19, and the
# normalised kernel sums (x ~100 for OpenSimplex2) and the ping-pong fold (x 2 strength)
# magnify rounding; 2e-5 is ~300 float32 ulps of 1
TOL = 2e-5


def tol(m: float, dims: int = 2) -> float:
    """TOL for lattice coordinates up to m units: float32 rounding grows with |coordinate|
    (faster in 3D, where the simplex types rotate the point first)."""
    return TOL * max(1.0, m / (40.0 if dims == 2 else 20.0))


# one fractal per type and dimension, every fractal mode covered in each
CASES = {
    2: {"value": dict(fractal="pingpong", ping_pong_strength=1.7),
        "value_cubic": dict(fractal="ridged", weighted_strength=0.4),
        "perlin": dict(fractal="fbm", weighted_strength=0.6),
        "opensimplex2": dict(fractal="none"),
        "opensimplex2s": dict(fractal="fbm")},
    3: {"value": dict(fractal="pingpong", ping_pong_strength=1.3),
        "value_cubic": dict(fractal="fbm", weighted_strength=0.3),
        "perlin": dict(fractal="ridged", weighted_strength=0.5),
        "opensimplex2": dict(fractal="fbm", weighted_strength=0.4),
        "opensimplex2s": dict(fractal="none")},
}
SHAPE = {2: (40, 72), 3: (7, 10, 13)}
OFFSET = {2: (-20.5, 13.0), 3: (-9.5, 4.0, 17.25)}


def case(ntype: str, dims: int, **kw) -> Noise:
    """The type's shared variant (octaves=1: the plain noise)."""
    return Noise(type=ntype, **{**dict(frequency=0.07, octaves=4, lacunarity=2.1, gain=0.55,
                                       seed=9), **CASES[dims][ntype], **kw})


def plain(ntype: str, dims: int, **kw) -> Noise:
    """The type's shared variant reduced to one octave: the noise itself for fbm
    (bounding 1) and none; ridged and ping-pong fold it (1 - 2|n|, the triangle wave)."""
    return case(ntype, dims, octaves=1, **kw)


@pytest.mark.parametrize("dims", [2, 3])
@pytest.mark.parametrize("ntype", TYPES)
def test_every_type_matches_reference(ntype, dims):
    d = case(ntype, dims)
    img = d.image(SHAPE[dims], offset=OFFSET[dims])
    ref = R.image(SHAPE[dims], offset=OFFSET[dims], **d.to_dict())
    assert img.dtype == np.float32 and img.shape == SHAPE[dims]
    assert np.abs(img - ref).max() < tol(40 * 0.07 * 2.1 ** 3, dims), (ntype, dims)


# every mode in 2D; in 3D the mode logic is the same code, so one mode exercises the third
# displacement axis
WARP_CASES = {2: [("single", "value_cubic"), ("progressive", "opensimplex2"),
                  ("independent", "perlin")],
              3: [("progressive", "perlin")]}


@pytest.mark.parametrize("dims", [2, 3])
def test_warps_match_reference(dims):
    base = case("opensimplex2s", dims)
    for warp, wtype in WARP_CASES[dims]:
        d = base.replace(warp=warp, warp_type=wtype, warp_amp=6.0, warp_frequency=0.05,
                         warp_octaves=3)
        img = d.image(SHAPE[dims])
        assert np.abs(img - R.image(SHAPE[dims], **d.to_dict())).max() < tol(30, dims), warp
        # the warp moves the noise
        assert np.abs(img - base.image(SHAPE[dims])).max() > 0.1, warp


def test_points_match_image_and_reference():
    d = Noise(type="opensimplex2", frequency=0.05, fractal="ridged", octaves=3,
              warp="progressive", warp_amp=8.0, seed=3)
    img = d.image((20, 30), offset=(5.0, -2.0))
    xs, ys = R.sample_grid((20, 30), (5.0, -2.0))
    np.testing.assert_array_equal(d.at(xs, ys), img)
    # 3D: points as x, y, z arrays and as one N x 3 array, against the volume
    v = case("opensimplex2", 3)
    vol = v.image(SHAPE[3], offset=OFFSET[3])
    g = [np.broadcast_to(c, SHAPE[3]).ravel() for c in R.sample_grid(SHAPE[3], OFFSET[3])]
    np.testing.assert_array_equal(v.at(*g), vol.ravel())
    np.testing.assert_array_equal(v.at(np.stack(g, -1)), vol.ravel())
    rng = np.random.default_rng(1)
    pts = rng.uniform(-300, 300, (4000, 3)).astype(np.float32)
    for dims in (2, 3):
        p = pts[:, :dims]
        d = case("perlin", dims)
        plan = T.lattice_plan((1,) * dims, d.frequency, d.octaves, d.lacunarity, False)
        ref = R.fractal_sum("perlin", p.T, plan, d.seed, d.fractal, d.gain,
                            d.weighted_strength)
        assert np.abs(d.at(p) - ref).max() < tol(300 * 0.07 * 2.1 ** 3, dims), dims


def _fold(d: Noise, n):
    """What one octave of d's fractal makes of the noise n."""
    if d.fractal == "ridged":
        return 1 - 2 * np.abs(n)
    if d.fractal == "pingpong":
        return (R.ping_pong((n + 1) * d.ping_pong_strength) - 0.5) * 2
    return n


def test_simplex_vertex_selection_is_complete():
    """The kernel's 3 (OpenSimplex2) or 4 (2S) vertices in 2D, 4 or 10 in 3D, against the
    reference's sum over all that can reach a point, on points packed near the borders
    where the selection changes."""
    rng = np.random.default_rng(7)
    n = 20000
    base = rng.integers(-20, 20, (3, n)).astype(np.float64)
    frac = rng.choice([0.0, 1e-3, 0.5, 1 - 1e-3], (3, n)) + rng.normal(0, 1e-3, (3, n))
    frac[1] = np.where(rng.random(n) < 0.3, frac[0] + rng.normal(0, 1e-3, n), frac[1])
    frac[2] = np.where(rng.random(n) < 0.3, 1 - frac[0] + rng.normal(0, 1e-3, n), frac[2])
    s = base + frac  # skewed (2D) or rotated (3D) lattice coordinates
    t = (s[0] + s[1]) * T.SKEW_G2
    pts = {2: np.stack([s[0] - t, s[1] - t]).astype(np.float32),
           3: np.stack(R.bcc_rotate(*s)).astype(np.float32)}
    for dims in (2, 3):
        for ntype in ("opensimplex2", "opensimplex2s"):
            d = plain(ntype, dims, frequency=1.0)
            raw = R.NOISES[ntype](T.seed_mix(d.seed), *pts[dims].astype(np.float64))
            gain = 2 * d.ping_pong_strength if d.fractal == "pingpong" else 2
            assert np.abs(d.at(*pts[dims]) - _fold(d, raw)).max() < gain * tol(25, dims), \
                (ntype, dims)


def test_bounds_are_bounds():
    """Each type's bound (its normaliser) is the largest |raw noise| any unit gradients
    give: best-case gradients at random points never exceed it, and come within 1% of it;
    in 3D over the cell's symmetric eighth [0, 1/2]^3."""
    b2, b3 = T.lattice_bounds(2), T.lattice_bounds(3)
    rng = np.random.default_rng(0)
    for dims, b in ((2, b2), (3, b3)):
        p = rng.random((dims, 100000)) * (1.0 if dims == 2 else 0.5)
        corners = list(np.ndindex(*([2] * dims)))
        q = [R._quintic(c) for c in p]
        best = sum(np.prod([qi if ci else 1 - qi for qi, ci in zip(q, c)], axis=0)
                   * np.sqrt(sum((pi - ci) ** 2 for pi, ci in zip(p, c))) for c in corners)
        assert best.max() <= b["perlin"] + 1e-12 and best.max() > 0.99 * b["perlin"], dims
        for ntype, r2 in ((("opensimplex2", T.OS2_R2), ("opensimplex2s", T.OS2S_R2)) if dims == 2
                          else (("opensimplex2", T.OS2_R2_3D), ("opensimplex2s", T.OS2S_R2_3D))):
            if dims == 2:
                tt = (p[0] + p[1]) * T.SKEW_G2
                pp = (p[0] - tt, p[1] - tt)
            else:
                pp = p
            tot = 0.0
            verts = T.simplex_vertices(dims)
            if dims == 3:  # those that can reach the box
                gap = np.maximum(np.maximum(-verts, verts - 0.5), 0.0)
                verts = verts[(gap ** 2).sum(1) < r2]
            for v in verts:
                d2 = sum((c - vc) ** 2 for c, vc in zip(pp, v))
                tot = tot + np.maximum(r2 - d2, 0) ** 4 * np.sqrt(d2)
            assert tot.max() <= b[ntype] * (1 + 1e-9) and tot.max() > 0.99 * b[ntype], (ntype, dims)
    # cubic: sum |w| of the four weights peaks at 3/2 (t = 1/2), per axis
    t = np.linspace(0, 1, 10001)
    w = np.abs([-t**3 + 2 * t**2 - t, t**3 - 2 * t**2 + 1, -t**3 + t**2 + t, t**3 - t**2]).sum(0)
    assert w.max() ** 2 == pytest.approx(b2["value_cubic"], abs=1e-9)
    assert w.max() ** 3 == pytest.approx(b3["value_cubic"], abs=1e-9)


@pytest.mark.parametrize("dims", [2, 3])
@pytest.mark.parametrize("ntype", TYPES)
def test_range_over_seeds(ntype, dims):
    worst = 0.0
    shape = (96, 96) if dims == 2 else (20, 24, 24)
    for seed in range(4):
        img = case(ntype, dims, frequency=0.11 + 0.03 * seed, seed=seed,
                   octaves=3).image(shape)
        assert np.isfinite(img).all()
        assert np.abs(img).max() <= 1.0
        worst = max(worst, float(np.abs(img).max()))
    assert worst > 0.25  # not a degenerate (flat or vanishing) output


def test_seed_determinism_and_layout_independence(monkeypatch):
    for dims, shape in ((2, (30, 333)), (3, (3, 5, 133))):
        wtype = dict(WARP_CASES[dims])["progressive"]  # the warp test's variant
        d = case("opensimplex2s", dims, warp="progressive", warp_type=wtype, warp_amp=10.0,
                 warp_frequency=0.05, warp_octaves=3, frequency=0.05, seed=11)
        a = d.image(shape)
        np.testing.assert_array_equal(a.view(np.uint32), d.image(shape).view(np.uint32))
        assert np.abs(a - d.replace(seed=12).image(shape)).max() > 0.1
        # runs of 7 in work-groups of 4; and one pixel per work-item in groups of 64 (the GPU
        # layout, 2D) or whole rows in groups of 1 (3D)
        for seg, local in ((7, 4), (1, 64) if dims == 2 else (133, 1)):
            monkeypatch.setattr(P, "_row_grid",
                                lambda h, w, dv, seg=seg, local=local: ((h * -(-w // seg),),
                                                                        (local,), seg))
            np.testing.assert_array_equal(d.image(shape), a)
        monkeypatch.undo()


TILE_SHAPE = {2: (64, 128), 3: (16, 32, 8)}
TILE_SHIFT = {2: (128.0, -64.0), 3: (-8.0, 32.0, 16.0)}


@pytest.mark.parametrize("dims", [2, 3])
def test_tileable_wraps(dims):
    shape, shift = TILE_SHAPE[dims], TILE_SHIFT[dims]
    odd = (50, 70) if dims == 2 else (10, 14, 18)
    for ntype in ("value", "value_cubic", "perlin"):
        d = case(ntype, dims, frequency=1 / 16, octaves=3, tileable=True, seed=5)
        if ntype == "perlin":  # and a warp, by the same type
            d = d.replace(warp="progressive", warp_type="perlin", warp_amp=6.0)
        a = d.image(shape)
        moved = d.image(shape, offset=shift)
        if d.warp == "none":
            # frequency 1/16 and power-of-two sizes: the shifted coordinates are exact, so
            # the wrap is bit-exact
            np.testing.assert_array_equal(moved, a)
        else:
            # within the rounding of the warped coordinates (|x| < 256: ulp/2 < 2^-16 px)
            assert np.abs(moved - a).max() < 1e-5
        # other sizes: the periods round to whole cells; the seams are no rougher than the
        # rest on any axis
        b = d.replace(frequency=0.09).image(odd)
        for ax in range(dims):
            seam = np.abs(np.take(b, 0, ax) - np.take(b, -1, ax)).max()
            inner = np.abs(np.diff(b, axis=ax)).max()
            assert seam <= inner * 1.05, (ntype, dims, ax)
    # without tiling: no such period
    u = case("value", dims, frequency=1 / 16, octaves=3, seed=5)
    assert np.abs(u.image(shape) - u.image(shape, offset=shift)).max() > 0.1


def test_simplex_cannot_tile():
    for ntype in ("opensimplex2", "opensimplex2s"):
        with pytest.raises(UsageError, match="cannot tile"):
            Noise(type=ntype, tileable=True)


def _step(d: Noise, p: np.ndarray, n: np.ndarray, eps: float) -> np.ndarray:
    """|noise(p + eps n) - noise(p - eps n)| at points p (dims x N), unit normals n."""
    a = (p + eps * n).astype(np.float32)
    b = (p - eps * n).astype(np.float32)
    return np.abs(d.at(*a) - d.at(*b))


@pytest.mark.parametrize("ntype", TYPES)
def test_continuous_across_cell_borders(ntype):
    """The step across a lattice face (2D: line) is no larger than the same step inside a
    cell: no seams at cell borders, in 2D and 3D."""
    rng = np.random.default_rng(3)
    eps = 2.0**-10
    for dims in (2, 3):
        d = plain(ntype, dims, frequency=1.0, seed=6)
        p = rng.uniform(-40, 40, (dims, 4000))
        p[0] = np.round(p[0])
        n = np.zeros_like(p)
        n[0] = 1.0
        across = _step(d, p, n, eps)
        inside = _step(d, p + n * 0.5, n, eps)
        assert across.max() <= 2 * max(inside.max(), 1e-6), dims


def test_simplex_continuous_where_the_vertex_choice_changes():
    """2D: across the triangles' diagonal edges. 3D: on each grid of the BCC lattice,
    across the planes where the nearest point, the largest-offset axis (OpenSimplex2) or
    the smallest-offset axis (2S) changes; the step there is no larger than at random
    points. The same four OpenSimplex2 vertices at K.jpg's r^2 = 0.6 do jump there (teeth)."""
    rng = np.random.default_rng(4)
    for ntype in ("opensimplex2", "opensimplex2s"):
        d = plain(ntype, 2, frequency=1.0, seed=6)
        s = np.floor(rng.uniform(-30, 30, 4000))
        vals = []
        for o in (-2.0**-12, 2.0**-12):
            xs, ys = s + 0.3 + o, s + 0.3 - o
            t = (xs + ys) * T.SKEW_G2
            vals.append(d.at((xs - t).astype(np.float32), (ys - t).astype(np.float32)))
        assert np.abs(vals[0] - vals[1]).max() < 0.02
    # 3D borders in the rotated frame (the rotation is its own inverse): grid A rounds at
    # frac 1/2, grid B at frac 0; the axis choice flips where two |offsets| are equal. Near
    # the origin and with a tiny step, so a jump of K.jpg's size stands out of the slope.
    eps = 2.0**-16
    m = 3000
    base = rng.integers(-2, 2, (3, m)).astype(np.float64)
    a = rng.uniform(0.05, 0.45, m)
    c_small = a * rng.uniform(0, 0.9, m)
    c_big = np.minimum(a + rng.uniform(0.02, 0.4, m), 0.49)
    u = rng.uniform(0, 1, (2, m))
    ex, diag = np.array([1.0, 0, 0]), np.array([1.0, -1.0, 0.0]) / np.sqrt(2)
    borders = [  # (rotated-frame points, normal)
        (base + np.stack([np.full(m, 0.5), u[0], u[1]]), ex),
        (base + np.stack([np.zeros(m), u[0], u[1]]), ex),
        (base + np.stack([a, a, c_small]), diag),            # A: largest two tie
        (base + 0.5 + np.stack([a, a, c_small]), diag),      # B: largest two tie
        (base + np.stack([a, a, c_big]), diag),              # A: smallest two tie
        (base + 0.5 + np.stack([a, a, -c_big]), diag),       # B: smallest two tie
    ]
    rand = base + rng.uniform(0, 1, (3, m))

    def ratio(f, pr, nr):
        """Largest step across the border over the largest step at random points."""
        nn = np.broadcast_to(nr[:, None], (3, m))
        return f(pr, nn).max() / f(rand, nn).max()

    for ntype in ("opensimplex2", "opensimplex2s"):
        d = plain(ntype, 3, frequency=1.0, seed=6)

        def kernel_step(pr, nn):
            return _step(d, np.stack(R.bcc_rotate(*pr)), np.stack(R.bcc_rotate(*nn)), eps)

        for k, (pr, nr) in enumerate(borders):
            assert ratio(kernel_step, pr, nr) <= 2, (ntype, k)

    # teeth: K.jpg's radius with the same vertex choice, in numpy, jumps across the
    # axis-choice border (up to 0.1^4 of kernel is left where a vertex drops out)
    def kjpg_step(pr, nn):
        return np.abs(_kjpg_os2(pr + eps * nn) - _kjpg_os2(pr - eps * nn))

    assert ratio(kjpg_step, *borders[2]) > 5


def _kjpg_os2(pr: np.ndarray, r2: float = 0.6) -> np.ndarray:
    """K.jpg's 3D OpenSimplex2 traversal (nearest point of each grid and its neighbour
    along the largest-offset axis) at radius r2, raw, at rotated-frame points (3 x N)."""
    sm = T.seed_mix(6)
    tot = 0.0
    for shift, mix in ((0.0, np.uint32(sm)), (0.5, np.uint32(sm) ^ np.uint32(T.BCC_FLIP))):
        q = pr - shift
        near = np.floor(q + 0.5)
        d = q - near
        ax = np.argmax(np.abs(d), axis=0)
        step = np.zeros_like(d)
        step[ax, np.arange(d.shape[1])] = np.sign(d[ax, np.arange(d.shape[1])])
        for v in (near, near + step):
            dv = q - v
            a = np.maximum(r2 - (dv ** 2).sum(0), 0.0)
            tot = tot + a ** 4 * R._grad(T.lattice_hash3(mix, *v.astype(np.int64)), *dv)
    return tot


def _axis_ratio(img: np.ndarray) -> float:
    """Power on the spectrum's axes (within 3 degrees) over the mean power at other angles,
    in the annulus that holds most of the energy."""
    p = np.abs(np.fft.fftshift(np.fft.fft2(img - img.mean()))) ** 2
    n = img.shape[0]
    ky, kx = np.mgrid[-n // 2:n // 2, -n // 2:n // 2]
    r = np.hypot(kx, ky)
    ang = np.degrees(np.arctan2(ky, kx)) % 90
    band = (r > n * 24 / 256) & (r < n * 100 / 256)
    axis = band & ((ang < 3) | (ang > 87))
    other = band & (ang > 10) & (ang < 80)
    return float(p[axis].mean() / p[other].mean())


def _axis_ratio3(vol: np.ndarray) -> float:
    """The same in 3D: power within 5 degrees of an axis over power beyond 15 degrees."""
    p = np.abs(np.fft.fftshift(np.fft.fftn(vol - vol.mean()))) ** 2
    n = vol.shape[0]
    k = np.mgrid[-n // 2:n // 2, -n // 2:n // 2, -n // 2:n // 2]
    r = np.sqrt((k ** 2).sum(0))
    with np.errstate(invalid="ignore", divide="ignore"):
        ang = np.degrees(np.arccos(np.clip(np.abs(k).max(0) / r, 0, 1)))
    band = (r > n * 24 / 256) & (r < n * 100 / 256)
    return float(p[band & (ang < 5)].mean() / p[band & (ang > 15)].mean())


def test_simplex_isotropy():
    """No axis-aligned artefacts in the power spectrum of OpenSimplex2/2S: the power along
    the axes is that of other directions (within the scatter of a periodogram), in 2D
    images, in axis-aligned slices of 3D noise, and in 3D volumes, where the square
    (cubic) lattice of value noise shows a clear excess."""
    ratios = {}
    for ntype in ("opensimplex2", "opensimplex2s", "value", "value_cubic", "perlin"):
        flat = plain(ntype, 2, frequency=1 / 8)
        sliced = plain(ntype, 3, frequency=1 / 8)
        vol = plain(ntype, 3, frequency=1 / 4)
        ratios[ntype] = (
            np.mean([_axis_ratio(flat.replace(seed=s).image((256, 256))) for s in range(4)]),
            np.mean([_axis_ratio(sliced.replace(seed=s).image((1, 256, 256),
                                                               offset=(0, 0, 10.3 * s))[0])
                     for s in range(4)]),
            np.mean([_axis_ratio3(vol.replace(seed=s).image((64, 64, 64))) for s in range(2)]))
    for ntype in ("opensimplex2", "opensimplex2s"):
        assert all(0.85 < r < 1.15 for r in ratios[ntype]), ratios
    # the measures see a square (cubic) lattice: value noise's axes stand out in each
    assert all(r > 1.3 for r in ratios["value"]), ratios
    assert ratios["value_cubic"][1] > 1.3 and ratios["perlin"][0] > 1.3, ratios


FNL_TYPES = {"value": "Value", "value_cubic": "ValueCubic", "perlin": "Perlin",
             "opensimplex2": "OpenSimplex2", "opensimplex2s": "OpenSimplex2S"}


def test_fractal_semantics_are_fastnoise_lites():
    """FastNoise Lite's own fractal output equals the reference's fractal combination of
    FastNoise Lite's single octaves (seed + o, frequency * lacunarity**o): the fractal
    semantics here are the documented ones, weighted strength and ping-pong included, in
    2D and 3D."""
    m = pytest.importorskip("pyfastnoiselite.pyfastnoiselite")
    rng = np.random.default_rng(2)
    kw = dict(octaves=4, lacunarity=1.9, gain=0.6, weighted_strength=0.45,
              ping_pong_strength=1.6)
    for fractal, fnl in (("fbm", "FBm"), ("ridged", "Ridged"), ("pingpong", "PingPong")):
        for dims, ntype in ((2, "opensimplex2"), (2, "value_cubic"), (3, "perlin")):
            coords = np.ascontiguousarray(rng.uniform(-500, 500, (dims, 2000)).astype(np.float32))

            def gen(freq, seed, ftype="None"):
                f = m.FastNoiseLite(seed)
                f.noise_type = getattr(m.NoiseType, "NoiseType_" + FNL_TYPES[ntype])
                f.frequency = freq
                f.fractal_type = getattr(m.FractalType, "FractalType_" + ftype)
                f.fractal_octaves = kw["octaves"]
                f.fractal_lacunarity = kw["lacunarity"]
                f.fractal_gain = kw["gain"]
                f.fractal_weighted_strength = kw["weighted_strength"]
                f.fractal_ping_pong_strength = kw["ping_pong_strength"]
                return f.gen_from_coords(coords).astype(np.float64)

            want = gen(0.02, 7, fnl)
            got = R.fractal_combine(lambda o: gen(np.float32(0.02 * 1.9 ** o), 7 + o), 4,
                                    fractal, 0.6, 0.45, 1.6)
            assert np.abs(got - want).max() < 1e-4, (ntype, fractal, dims)


def test_cellular_through_the_description():
    """Cellular with a fractal and a warp, as an image, a volume and points: the numpy
    reference's brute force at the (reference-)warped coordinates times each octave's
    frequency, folded as FastNoise Lite folds octaves."""
    for dims, shape, ref_at in ((2, (12, 20), RC.cellular_at), (3, (5, 6, 7), RC.cellular3_at)):
        offset = (10.0,) * dims  # warped coordinates stay positive: in the reference's domain
        d = Noise(type="cellular", frequency=0.11, fractal="fbm", octaves=3, gain=0.6,
                  weighted_strength=0.3, warp="progressive", warp_type="perlin", warp_amp=4.0,
                  cellular_return="f2-f1", seed=4)
        got = d.image(shape, offset=offset)
        grid = [c.astype(np.float64) for c in np.broadcast_arrays(*R.sample_grid(shape, offset))]
        plan = T.lattice_plan(shape, 0.11, 3, 2.0, False)
        p = R.warp_coords("progressive", "perlin", grid, plan, 4, 4.0, 0.6)

        def octave(o):
            q = np.stack([c.ravel() for c in p], -1).astype(np.float32) * np.float32(plan[o][0])
            # unbounded cells: the reference's domain just has to hold the samples
            cells = int(np.ceil(q.max())) + 1
            return ref_at(q, cells, "f2-f1", "euclidean", 1.0, tileable=False, seed=4 + o)

        want = R.fractal_combine(octave, 3, "fbm", 0.6, 0.3).reshape(shape)
        assert np.abs(got - want).max() < 1e-4, dims
        # points: the same as the image's samples
        g = np.stack([c.ravel() for c in np.broadcast_arrays(*R.sample_grid(shape, offset))], -1)
        np.testing.assert_array_equal(d.at(g), got.ravel())
    # tileable cellular with a fractal: each octave's cells divide the image
    t = Noise(type="cellular", frequency=1 / 16, fractal="fbm", octaves=2, tileable=True)
    a = t.image((32, 64))
    np.testing.assert_array_equal(t.image((32, 64), offset=(64.0, 32.0)), a)
    assert np.abs(a - t.replace(tileable=False).image((32, 64))).max() > 0.01


def test_description_round_trip_and_registry():
    d = Noise(type="perlin", fractal="ridged", octaves=5, warp="independent", seed=3)
    assert Noise.from_dict(d.to_dict()) == d
    assert d.to_dict() == dict(type="perlin", fractal="ridged", octaves=5,
                               warp="independent", seed=3)
    from gpgpu_fx.registry import get

    spec = get("noise")
    assert spec.inputs == ()
    fields = {f for f in Noise.__dataclass_fields__}
    assert fields <= set(spec.params)
    with pytest.raises(UsageError, match="unknown noise field"):
        Noise.from_dict({"typo": 1})


@pytest.mark.parametrize("kw", [dict(type="simplex"), dict(fractal="turbulence"),
                                dict(frequency=0), dict(frequency=np.inf), dict(octaves=0),
                                dict(octaves=17), dict(gain=np.nan), dict(lacunarity=np.inf),
                                dict(weighted_strength=1.5), dict(warp="twirl"),
                                dict(warp_amp=-1), dict(seed=1.5), dict(ping_pong_strength=0),
                                dict(cellular_return="f3"), dict(cellular_metric="l2"),
                                dict(gain=1e30, fractal="fbm", octaves=16)])
def test_bad_descriptions_are_usage_errors(kw):
    with pytest.raises(UsageError):
        gpgpu_fx.noise((8, 8), **kw)


def test_refuses_shapes_and_coordinates_float32_cannot_hold():
    for kw in (dict(offset=(1e12, 0)), dict(offset=(np.nan, 0)), dict(frequency=1e30),
               dict(frequency=1.0, fractal="fbm", octaves=16, lacunarity=8.0)):
        with pytest.raises(UsageError):
            gpgpu_fx.noise((8, 8), **kw)
    for shape, offset in (((8,), None), ((2, 2, 2, 2), None), ((4, 0, 4), None),
                          ((4, 4, 4), (0.0, 0.0)), ((4, 4), (0.0, 0.0, 1.0))):
        with pytest.raises(UsageError):
            gpgpu_fx.noise(shape, offset=offset)
    with pytest.raises(UsageError):
        Noise().at([1e30], [0.0])
    with pytest.raises(UsageError):
        Noise().at(np.zeros((5, 4)))


def test_volume_to_device_and_pipeline_toml_node():
    from gpgpu_fx.image import DeviceImage
    from gpgpu_fx.pipeline import Pipeline

    d = case("value", 3)
    dv = d.image(SHAPE[3], to_device=True)
    assert isinstance(dv, DeviceImage) and dv.shape == (SHAPE[3][0] * SHAPE[3][1], SHAPE[3][2])
    np.testing.assert_array_equal(dv.to_numpy().reshape(SHAPE[3]), d.image(SHAPE[3]))
    p = Pipeline.from_dict({"nodes": {"tex": {"effect": "noise", "params": {
        "shape": [32, 48], "type": "opensimplex2", "fractal": "ridged", "octaves": 3,
        "warp": "progressive", "warp_amp": 8.0, "frequency": 0.05, "seed": 3}}},
        "outputs": [{"source": "tex"}]})
    res = p.run({})
    want = Noise(type="opensimplex2", fractal="ridged", octaves=3, warp="progressive",
                 warp_amp=8.0, frequency=0.05, seed=3).image((32, 48))
    np.testing.assert_array_equal(res.outputs["tex"], want)


def test_cli_description(tmp_path):
    from gpgpu_fx.cli.main import main
    from gpgpu_fx.io import read_image

    out = tmp_path / "n.exr"
    assert main(["noise", "-o", str(out), "--size", "48x32", "--type", "opensimplex2",
                 "--fractal", "ridged", "--warp", "progressive", "--frequency", "0.05",
                 "--octaves", "3", "--warp-amp", "8", "--seed", "3", "--raw"]) == 0
    want = Noise(type="opensimplex2", fractal="ridged", warp="progressive", frequency=0.05,
                 octaves=3, warp_amp=8.0, seed=3).image((32, 48))
    np.testing.assert_array_equal(np.asarray(read_image(out)).reshape(32, 48), want)
    # --z: a slice of the 3D noise, voxel centres at z
    d = case("opensimplex2", 3)
    assert main(["noise", "-o", str(out), "--size", "24x16", "--type", "opensimplex2",
                 "--fractal", "fbm", "--weighted-strength", "0.4", "--frequency", "0.07",
                 "--octaves", "4", "--lacunarity", "2.1", "--gain", "0.55", "--seed", "9",
                 "--z", "3.25", "--raw"]) == 0
    want = d.at(*[np.broadcast_to(c, (16, 24)) for c in R.sample_grid((16, 24))],
                np.full((16, 24), 3.25, np.float32))
    np.testing.assert_array_equal(np.asarray(read_image(out)).reshape(16, 24), want)
    assert main(["noise", "-o", str(out), "--type", "opensimplex2", "--tileable"]) == 2
    assert main(["noise", "-o", str(out), "--fractal", "fbm", "--gain", "inf"]) == 2
