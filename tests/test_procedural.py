"""Procedural noise (gpgpu_fx.Noise): every lattice type, fractal and warp against the numpy
reference; range, seeds, tiling, continuity, isotropy of the simplex types; the fractal
semantics against FastNoise Lite itself; the description from Python, TOML and the CLI."""

from __future__ import annotations

import numpy as np
import pytest

import gpgpu_fx
from gpgpu_fx import _noise_tables as T
from gpgpu_fx.effects import procedural as P
from gpgpu_fx.effects.procedural import Noise
from gpgpu_fx.errors import UsageError
from gpgpu_fx.reference import procedural as R

TYPES = T.LATTICE_TYPES
# float32 against float64: lattice coordinates up to ~40 units round by < 2^-19, and the
# normalised kernel sums (x ~100 for OpenSimplex2) and the ping-pong fold (x 2 strength)
# magnify rounding; 2e-5 is ~300 float32 ulps of 1
TOL = 2e-5


def tol(m: float) -> float:
    """TOL for lattice coordinates up to m units: float32 rounding grows with |coordinate|."""
    return TOL * max(1.0, m / 40.0)


@pytest.mark.parametrize("ntype", TYPES)
def test_every_type_and_fractal_matches_reference(ntype):
    for fractal, ws in (("none", 0.0), ("fbm", 0.0), ("fbm", 0.6), ("ridged", 0.4),
                        ("pingpong", 0.3)):
        kw = dict(type=ntype, frequency=0.07, fractal=fractal, octaves=4, lacunarity=2.1,
                  gain=0.55, weighted_strength=ws, ping_pong_strength=1.7, seed=9)
        img = gpgpu_fx.noise((40, 72), offset=(-20.5, 13.0), **kw)
        ref = R.image((40, 72), offset=(-20.5, 13.0), **kw)
        assert img.dtype == np.float32 and img.shape == (40, 72)
        assert np.abs(img - ref).max() < TOL, (ntype, fractal, ws)


@pytest.mark.parametrize("warp", ["single", "progressive", "independent"])
@pytest.mark.parametrize("wtype", ["opensimplex2", "perlin", "value_cubic"])
def test_warps_match_reference(warp, wtype):
    kw = dict(type="opensimplex2s", frequency=0.04, fractal="fbm", octaves=3, warp=warp,
              warp_type=wtype, warp_amp=12.0, warp_frequency=0.03, warp_octaves=3, seed=4)
    img = gpgpu_fx.noise((36, 50), **kw)
    assert np.abs(img - R.image((36, 50), **kw)).max() < TOL
    # the warp moves the image: not the unwarped noise
    plain = gpgpu_fx.noise((36, 50), **{**kw, "warp": "none"})
    assert np.abs(img - plain).max() > 0.1


def test_points_match_image_and_reference():
    d = Noise(type="opensimplex2", frequency=0.05, fractal="ridged", octaves=3,
              warp="progressive", warp_amp=8.0, seed=3)
    img = d.image((20, 30), offset=(5.0, -2.0))
    xs, ys = R.pixel_grid((20, 30), (5.0, -2.0))
    np.testing.assert_array_equal(d.at(xs, ys), img)
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-300, 300, (2, 5000)).astype(np.float32)
    plan = T.lattice_plan((1, 1), 0.05, 3, 2.0, False)
    ref = R.fractal_sum("opensimplex2", x, y, plan, 3, "ridged")
    got = d.replace(warp="none").at(x, y)
    assert np.abs(got - ref).max() < tol(300 * 0.05 * 4)


def test_simplex_vertex_selection_is_complete():
    """The kernel's 3 (OpenSimplex2) or 4 (2S) vertices against the reference's sum over all
    16 neighbours, on points packed near the triangles' edges and corners."""
    rng = np.random.default_rng(7)
    base = rng.integers(-50, 50, (2, 20000)).astype(np.float64)
    frac = rng.choice([0.0, 1e-3, 0.5, 1 - 1e-3], (2, 20000)) + rng.normal(0, 1e-3, (2, 20000))
    s = (base + frac)  # skewed lattice coordinates, then unskewed to real coordinates
    t = (s[0] + s[1]) * T.SKEW_G2
    x, y = (s[0] - t).astype(np.float32), (s[1] - t).astype(np.float32)
    for ntype in ("opensimplex2", "opensimplex2s"):
        got = Noise(type=ntype, frequency=1.0, seed=2).at(x, y)
        want = R.NOISES[ntype](T.seed_mix(2), x.astype(np.float64), y.astype(np.float64))
        assert np.abs(got - want).max() < tol(60), ntype


def test_bounds_are_bounds():
    """Each type's bound (its normaliser) is the largest |raw noise| any gradients give:
    best-case gradients at random points never exceed it, and come within 0.5% of it."""
    b = T.lattice_bounds()
    rng = np.random.default_rng(0)
    p = rng.random((2, 200000))
    # gradient noise: corner weight times |offset| (the best gradient points along it)
    u, v = (R._quintic(c) for c in p)
    best = ((1 - u) * (1 - v) * np.hypot(p[0], p[1]) + u * (1 - v) * np.hypot(p[0] - 1, p[1])
            + (1 - u) * v * np.hypot(p[0], p[1] - 1) + u * v * np.hypot(p[0] - 1, p[1] - 1))
    assert best.max() <= b["perlin"] + 1e-12 and best.max() > 0.995 * b["perlin"]
    for ntype, r2 in (("opensimplex2", T.OS2_R2), ("opensimplex2s", T.OS2S_R2)):
        tt = (p[0] + p[1]) * T.SKEW_G2
        x0, y0 = p[0] - tt, p[1] - tt
        tot = 0.0
        for i in range(-1, 3):
            for j in range(-1, 3):
                dx, dy = x0 - (i - (i + j) * T.SKEW_G2), y0 - (j - (i + j) * T.SKEW_G2)
                d2 = dx * dx + dy * dy
                tot = tot + np.maximum(r2 - d2, 0) ** 4 * np.sqrt(d2)
        assert tot.max() <= b[ntype] * (1 + 1e-9) and tot.max() > 0.995 * b[ntype], ntype
    # cubic: sum |w| of the four weights peaks at 3/2 (t = 1/2)
    t = np.linspace(0, 1, 10001)
    w = np.abs([-t**3 + 2 * t**2 - t, t**3 - 2 * t**2 + 1, -t**3 + t**2 + t, t**3 - t**2]).sum(0)
    assert w.max() ** 2 == pytest.approx(b["value_cubic"], abs=1e-9)


@pytest.mark.parametrize("ntype", TYPES)
def test_range_over_seeds_and_fractals(ntype):
    worst = 0.0
    for seed, fractal in enumerate(["none", "fbm", "ridged", "pingpong"] * 2):
        img = gpgpu_fx.noise((96, 96), type=ntype, frequency=0.11 + 0.03 * seed, seed=seed,
                             fractal=fractal, octaves=3, weighted_strength=0.5 * (seed % 2))
        assert np.isfinite(img).all()
        assert np.abs(img).max() <= 1.0
        worst = max(worst, float(np.abs(img).max()))
    assert worst > 0.5


def test_seed_determinism_and_layout_independence(monkeypatch):
    kw = dict(type="opensimplex2s", frequency=0.05, fractal="pingpong", octaves=3,
              warp="progressive", warp_amp=10.0, seed=11)
    a = gpgpu_fx.noise((30, 333), **kw)
    np.testing.assert_array_equal(a.view(np.uint32), gpgpu_fx.noise((30, 333), **kw).view(np.uint32))
    assert np.abs(a - gpgpu_fx.noise((30, 333), **{**kw, "seed": 12})).max() > 0.1
    for seg, local in ((7, 4), (1, 64), (333, 1)):
        monkeypatch.setattr(P, "_row_grid", lambda h, w, d: ((h * -(-w // seg),), (local,), seg))
        np.testing.assert_array_equal(gpgpu_fx.noise((30, 333), **kw), a)


@pytest.mark.parametrize("ntype", ["value", "value_cubic", "perlin"])
def test_tileable_wraps(ntype):
    kw = dict(type=ntype, frequency=1 / 16, fractal="fbm", octaves=3, tileable=True, seed=5,
              warp="progressive", warp_type="perlin", warp_amp=6.0)
    a = gpgpu_fx.noise((64, 128), **kw)
    # frequency 1/16 and power-of-two sizes: the shifted coordinates are exact, so the
    # wrap is bit-exact without a warp, and within the rounding of the warped
    # coordinates (|x| < 256: ulp/2 < 2^-16 px) with one
    plain = {**kw, "warp": "none"}
    np.testing.assert_array_equal(gpgpu_fx.noise((64, 128), offset=(128, -64), **plain),
                                  gpgpu_fx.noise((64, 128), **plain))
    assert np.abs(gpgpu_fx.noise((64, 128), offset=(128, -64), **kw) - a).max() < 1e-5
    # other sizes: the periods round to whole cells; the seam is no rougher than the rest
    b = gpgpu_fx.noise((50, 70), **{**kw, "frequency": 0.09})
    seam_x = np.abs(b[:, 0] - b[:, -1]).max()
    seam_y = np.abs(b[0] - b[-1]).max()
    inner = max(np.abs(np.diff(b, axis=1)).max(), np.abs(np.diff(b, axis=0)).max())
    assert max(seam_x, seam_y) <= inner * 1.05
    # without tiling: no such period
    c = gpgpu_fx.noise((64, 128), **{**kw, "tileable": False})
    d = gpgpu_fx.noise((64, 128), offset=(128, 0), **{**kw, "tileable": False})
    assert np.abs(c - d).max() > 0.1


def test_simplex_cannot_tile():
    for ntype in ("opensimplex2", "opensimplex2s"):
        with pytest.raises(UsageError, match="cannot tile"):
            Noise(type=ntype, tileable=True)


@pytest.mark.parametrize("ntype", TYPES)
def test_continuous_across_cell_borders(ntype):
    """The step across a lattice line (or simplex edge) is no larger than the same step
    inside a cell: no seams at cell borders."""
    d = Noise(type=ntype, frequency=1.0, seed=6)
    rng = np.random.default_rng(3)
    eps = np.float32(2.0**-10)
    k = rng.integers(-40, 40, 4000).astype(np.float32)
    y = rng.uniform(-40, 40, 4000).astype(np.float32)
    across = np.abs(d.at(k + eps, y) - d.at(k - eps, y))
    inside = np.abs(d.at(k + np.float32(0.5) + eps, y) - d.at(k + np.float32(0.5) - eps, y))
    assert across.max() <= 2 * max(inside.max(), 1e-6)
    # and along the simplex lattice's diagonal edges (xs = ys in skewed coordinates)
    if ntype.startswith("opensimplex"):
        s = rng.uniform(-30, 30, 4000)
        base = np.floor(s)
        off = np.array([-1, 1]) * 2.0**-12
        vals = []
        for o in off:
            xs, ys = base + 0.3 + o, base + 0.3 - o
            t = (xs + ys) * T.SKEW_G2
            vals.append(d.at((xs - t).astype(np.float32), (ys - t).astype(np.float32)))
        assert np.abs(vals[0] - vals[1]).max() < 0.02


def _axis_ratio(img: np.ndarray) -> float:
    """Power on the spectrum's axes (within 2 degrees) over the mean power at other angles,
    in the annulus that holds most of the energy."""
    p = np.abs(np.fft.fftshift(np.fft.fft2(img - img.mean()))) ** 2
    n = img.shape[0]
    ky, kx = np.mgrid[-n // 2:n // 2, -n // 2:n // 2]
    r = np.hypot(kx, ky)
    ang = np.degrees(np.arctan2(ky, kx)) % 90
    band = (r > 24) & (r < 100)
    axis = band & ((ang < 3) | (ang > 87))
    other = band & (ang > 10) & (ang < 80)
    return float(p[axis].mean() / p[other].mean())


def test_simplex_isotropy():
    """No axis-aligned artefacts in the power spectrum of OpenSimplex2/2S: the power along
    the axes is that of other directions (within the scatter of a periodogram), where value
    noise on its square lattice shows a clear excess."""
    ratios = {}
    for ntype in ("opensimplex2", "opensimplex2s", "value", "perlin"):
        ratios[ntype] = np.mean([_axis_ratio(gpgpu_fx.noise((256, 256), type=ntype,
                                                            frequency=1 / 8, seed=s))
                                 for s in range(4)])
    assert 0.85 < ratios["opensimplex2"] < 1.15, ratios
    assert 0.85 < ratios["opensimplex2s"] < 1.15, ratios
    # the test can see a square lattice
    assert ratios["value"] > 1.3 and ratios["perlin"] > 1.3, ratios


FNL_TYPES = {"value": "Value", "value_cubic": "ValueCubic", "perlin": "Perlin",
             "opensimplex2": "OpenSimplex2", "opensimplex2s": "OpenSimplex2S"}


@pytest.mark.parametrize("fractal,fnl", [("fbm", "FBm"), ("ridged", "Ridged"),
                                         ("pingpong", "PingPong")])
def test_fractal_semantics_are_fastnoise_lites(fractal, fnl):
    """FastNoise Lite's own fractal output equals the reference's fractal combination of
    FastNoise Lite's single octaves (seed + o, frequency * lacunarity**o): the fractal
    semantics here are the documented ones, weighted strength and ping-pong included."""
    m = pytest.importorskip("pyfastnoiselite.pyfastnoiselite")
    rng = np.random.default_rng(2)
    coords = np.ascontiguousarray(rng.uniform(-500, 500, (2, 4000)).astype(np.float32))
    for ntype in ("opensimplex2", "perlin", "value_cubic"):
        kw = dict(octaves=4, lacunarity=1.9, gain=0.6, weighted_strength=0.45,
                  ping_pong_strength=1.6)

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
        got = R.fractal_combine(lambda o: gen(np.float32(0.02 * 1.9 ** o), 7 + o), 4, fractal,
                                0.6, 0.45, 1.6)
        assert np.abs(got - want).max() < 1e-4, (ntype, fractal)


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
                                dict(type="cellular", fractal="fbm"),
                                dict(gain=1e30, fractal="fbm", octaves=16)])
def test_bad_descriptions_are_usage_errors(kw):
    with pytest.raises(UsageError):
        gpgpu_fx.noise((8, 8), **kw)


def test_refuses_coordinates_float32_cannot_hold():
    for kw in (dict(offset=(1e12, 0)), dict(offset=(np.nan, 0)), dict(frequency=1e30),
               dict(frequency=1.0, fractal="fbm", octaves=16, lacunarity=8.0)):
        with pytest.raises(UsageError):
            gpgpu_fx.noise((8, 8), **kw)
    with pytest.raises(UsageError):
        Noise().at([1e30], [0.0])


def test_pipeline_toml_node():
    from gpgpu_fx.pipeline import Pipeline

    p = Pipeline.from_dict({"nodes": {"tex": {"effect": "noise", "params": {
        "shape": [32, 48], "type": "opensimplex2", "fractal": "ridged", "octaves": 4,
        "warp": "progressive", "warp_amp": 9.0, "seed": 2}}}, "outputs": [{"source": "tex"}]})
    res = p.run({})
    want = Noise(type="opensimplex2", fractal="ridged", octaves=4, warp="progressive",
                 warp_amp=9.0, seed=2).image((32, 48))
    np.testing.assert_array_equal(res.outputs["tex"], want)


def test_cli_description(tmp_path):
    from gpgpu_fx.cli.main import main
    from gpgpu_fx.io import read_image

    out = tmp_path / "n.exr"
    assert main(["noise", "-o", str(out), "--size", "48x32", "--type", "opensimplex2",
                 "--fractal", "ridged", "--warp", "progressive", "--frequency", "0.05",
                 "--octaves", "4", "--warp-amp", "7", "--seed", "3", "--raw"]) == 0
    want = Noise(type="opensimplex2", fractal="ridged", warp="progressive", frequency=0.05,
                 octaves=4, warp_amp=7.0, seed=3).image((32, 48))
    np.testing.assert_array_equal(np.asarray(read_image(out)).reshape(32, 48), want)
    assert main(["noise", "-o", str(out), "--type", "opensimplex2", "--tileable"]) == 2
    assert main(["noise", "-o", str(out), "--fractal", "fbm", "--gain", "inf"]) == 2
