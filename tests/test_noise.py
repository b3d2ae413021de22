"""Noise: Perlin's improved noise against his published algorithm and value, 2D noise and
fBm against the numpy reference, range and tileability, and dynamic ("moving") noise's
table walk, determinism and bounded change per step."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gpgpu_fx
from gpgpu_fx.effects import noise as N
from gpgpu_fx.errors import UsageError
from gpgpu_fx.reference import noise as R
from gpgpu_fx.runtime import get_device

# The 16 gradients of "Improving Noise" (Perlin 2002): 12 cube-edge directions, then
# (1,1,0), (0,-1,1), (-1,1,0), (0,-1,-1) repeated to fill 16.
PAPER_GRADIENTS = [(1, 1, 0), (-1, 1, 0), (1, -1, 0), (-1, -1, 0), (1, 0, 1), (-1, 0, 1),
                   (1, 0, -1), (-1, 0, -1), (0, 1, 1), (0, -1, 1), (0, 1, -1), (0, -1, -1),
                   (1, 1, 0), (0, -1, 1), (-1, 1, 0), (0, -1, -1)]


@pytest.fixture(scope="module")
def dev():
    return get_device()


@pytest.fixture(scope="module")
def fp64(dev):
    if not dev.info.fp64:
        pytest.skip(f"{dev.info.label} has no fp64")
    return dev


def paper_noise(x: float, y: float, z: float) -> float:
    """Scalar improved noise written from the paper: gradient table and dot products."""
    p = [int(v) for v in R.PERLIN_PERM] * 2
    X, Y, Z = (math.floor(c) & 255 for c in (x, y, z))
    x, y, z = x - math.floor(x), y - math.floor(y), z - math.floor(z)

    def fade(t):
        return t * t * t * (t * (t * 6 - 15) + 10)

    def g(h, dx, dy, dz):
        gx, gy, gz = PAPER_GRADIENTS[h & 15]
        return gx * dx + gy * dy + gz * dz

    def corner(i, j, k):
        return g(p[p[p[X + i] + Y + j] + Z + k], x - i, y - j, z - k)

    def lerp(t, a, b):
        return a + t * (b - a)

    u, v, w = fade(x), fade(y), fade(z)
    return lerp(w, lerp(v, lerp(u, corner(0, 0, 0), corner(1, 0, 0)),
                        lerp(u, corner(0, 1, 0), corner(1, 1, 0))),
                lerp(v, lerp(u, corner(0, 0, 1), corner(1, 0, 1)),
                        lerp(u, corner(0, 1, 1), corner(1, 1, 1))))


def corner_codes(x, y, z) -> set[int]:
    """Gradient codes (hash & 15) the 8 corners of these points' cells use."""
    p = np.tile(R.PERLIN_PERM.astype(np.int64), 2)
    X, Y, Z = (np.floor(c).astype(np.int64) & 255 for c in (x, y, z))
    codes = set()
    for i in (0, 1):
        for j in (0, 1):
            for k in (0, 1):
                codes |= set((p[p[p[X + i] + Y + j] + Z + k] & 15).tolist())
    return codes


def test_permutation_is_perlins():
    assert sorted(R.PERLIN_PERM.tolist()) == list(range(256))
    assert R.PERLIN_PERM[:6].tolist() == [151, 160, 137, 91, 90, 15]
    assert R.PERLIN_PERM[-4:].tolist() == [215, 61, 156, 180]
    assert R.permutation(0).tolist() == R.PERLIN_PERM.tolist()
    assert sorted(R.permutation(7).tolist()) == list(range(256))
    assert R.permutation(7).tolist() != R.PERLIN_PERM.tolist()


def test_reference_grad_is_the_papers_table():
    x, y, z = 0.3, -1.7, 2.9
    for h in range(16):
        gx, gy, gz = PAPER_GRADIENTS[h]
        assert R.grad(h, x, y, z) == gx * x + gy * y + gz * z


def test_published_value(fp64):
    assert R.improved_noise(3.14, 42, 7) == 0.13691995878400012
    assert paper_noise(3.14, 42, 7) == 0.13691995878400012
    assert gpgpu_fx.improved_noise(3.14, 42, 7) == 0.13691995878400012
    assert gpgpu_fx.improved_noise(3.14, 42, 7, precision="double") == 0.13691995878400012


def test_reference_matches_paper_formulation():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-600, 600, (3, 300))
    ref = R.improved_noise(*pts)
    assert corner_codes(*pts) == set(range(16))
    for k in range(pts.shape[1]):
        assert ref[k] == paper_noise(*pts[:, k])


def test_double_kernel_bit_exact(fp64):
    rng = np.random.default_rng(0)
    pts = np.concatenate([rng.uniform(-300, 300, (3, 40000)),
                          rng.uniform(-1e6, 1e6, (3, 20000)),
                          np.round(rng.uniform(-50, 50, (3, 2000)), 1)], axis=1)
    assert corner_codes(*pts) == set(range(16))
    out = N.improved_noise(*pts, precision="double", device=fp64)
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out, R.improved_noise(*pts))


def test_zero_at_lattice_points_and_broadcast(dev):
    g = np.arange(-5, 6, dtype=np.float64)
    out = N.improved_noise(g[:, None, None], g[None, :, None], g[None, None, :], device=dev)
    assert out.shape == (11, 11, 11)
    assert np.all(out == 0)
    assert N.improved_noise(np.zeros(0), 0, 0, device=dev).shape == (0,)


def test_float32_error_bound_at_large_coordinates(dev):
    rng = np.random.default_rng(5)
    mag = 10.0 ** rng.uniform(-1, 6, 60000)
    pts = mag * rng.choice([-1.0, 1.0], (3, 60000)) * rng.uniform(0.5, 1.0, (3, 60000))
    ref = R.improved_noise(*pts)
    f32 = N.improved_noise(*pts, precision="float", device=dev)
    assert f32.dtype == np.float32
    assert np.abs(f32.astype(np.float64) - ref).max() < 2e-6
    # why the host split exists: float32 coordinates lose the fraction far out
    far = np.abs(pts).max(axis=0) > 1e5
    raw = N.improved_noise_float_raw(*pts[:, far], device=dev)
    assert np.abs(raw - ref[far]).max() > 1e-2


def test_precision_argument(dev):
    with pytest.raises(UsageError):
        N.improved_noise(1, 2, 3, precision="half", device=dev)
    with pytest.raises(UsageError):
        N.improved_noise(np.nan, 2, 3, device=dev)
    if not dev.info.fp64:
        with pytest.raises(UsageError):
            N.improved_noise(1, 2, 3, precision="double", device=dev)


# -- 2D noise -------------------------------------------------------------------------------
def test_noise2_bound_is_derived():
    x, y, b = R.noise2_argmax()
    assert b == pytest.approx(N.NOISE2_BOUND, abs=1e-12)
    assert b > 1.5  # the cell centre (1.5) is not the maximum
    rng = np.random.default_rng(1)
    # the bound is a bound: random gradient choices at random points never exceed it
    pts = rng.uniform(0, 1, (2, 20000))
    for _ in range(20):
        g = R.GRAD2[rng.integers(0, 8, (4, 1))]
        corners = [(0, 0), (1, 0), (0, 1), (1, 1)]
        n = [g[c, :, 0] * (pts[0] - cx) + g[c, :, 1] * (pts[1] - cy)
             for c, (cx, cy) in enumerate(corners)]
        u, v = R.fade(pts[0]), R.fade(pts[1])
        val = R.lerp(v, R.lerp(u, n[0], n[1]), R.lerp(u, n[2], n[3]))
        assert np.abs(val).max() <= b


def test_kernel_reaches_the_bound(dev):
    """Set the four corner gradients of cell (0, 0) to the maximising ones: one pixel
    sampling the argmax gives 1 (the normalised maximum), and nothing exceeds 1."""
    x, y, _ = R.noise2_argmax()
    dn = N.DynamicNoise((1, 1), 1.0, seed=0, offset=(x - 0.5, y - 0.5), device=dev)
    perm = R.permutation(0)
    table = dn.table.copy()
    for cx, cy in [(0, 0), (1, 0), (0, 1), (1, 1)]:
        dots = R.GRAD2 @ np.array([x - cx, y - cy])
        table[R.cell_index(cx, cy, perm)] = (7 << 4) | int(np.argmax(dots))
    assert len({int(R.cell_index(cx, cy, perm)) for cx in (0, 1) for cy in (0, 1)}) == 4
    dn.table = table
    assert dn.image()[0, 0] == pytest.approx(1.0, abs=2e-6)
    img = N.perlin((256, 256), 3.3, seed=11, device=dev)
    assert np.abs(img).max() <= 1.0


@pytest.mark.parametrize("cfg", [
    dict(shape=(96, 130), scale=32.0),
    dict(shape=(64, 77), scale=8.0, seed=4),  # cell walk at its threshold
    dict(shape=(64, 77), scale=7.9, seed=4),  # block gather just below it
    dict(shape=(50, 91), scale=2.5, octaves=3, offset=(-13.25, 7.0)),
    dict(shape=(40, 60), scale=0.6, seed=9),
    dict(shape=(128, 96), scale=20.0, octaves=4, lacunarity=2.3, gain=0.6, tileable=True),
    dict(shape=(64, 90), scale=3.0, octaves=2, tileable=True, offset=(5.0, -7.0), seed=2),
])
def test_perlin_matches_reference(dev, cfg):
    out = N.perlin(device=dev, **cfg)
    assert out.dtype == np.float32 and out.shape == cfg["shape"]
    ref = R.perlin(**cfg)
    assert np.abs(out - ref).max() < 2e-6
    assert np.abs(out).max() <= 1.0


def test_perlin_range_over_seeds(dev):
    worst = 0.0
    for seed in range(12):
        img = N.perlin((128, 128), 5.0 + seed, octaves=1 + seed % 3, seed=seed, device=dev)
        worst = max(worst, float(np.abs(img).max()))
    assert 0.5 < worst <= 1.0


@pytest.mark.parametrize("seg,local", [(7, 4), (1, 64)])  # (1, 64): the GPU layout
def test_perlin_independent_of_run_length(dev, monkeypatch, seg, local):
    kw = dict(octaves=3, seed=2, device=dev)
    base = N.perlin((40, 333), 6.0, **kw), N.improved_noise_slice((40, 333), 20.0, 3.7, device=dev)
    monkeypatch.setattr(N, "_row_grid", lambda h, w, d: ((h * -(-w // seg),), (local,), seg))
    np.testing.assert_array_equal(N.perlin((40, 333), 6.0, **kw), base[0])
    np.testing.assert_array_equal(N.improved_noise_slice((40, 333), 20.0, 3.7, device=dev), base[1])


def test_tileable_wraps(dev):
    # scale 32 on 256 x 128: frequency 1/32 is exact in float, so shifting by the image
    # size lands on the same lattice fractions: the wrap is bit-exact
    a = N.perlin((128, 256), 32.0, octaves=3, tileable=True, device=dev)
    b = N.perlin((128, 256), 32.0, octaves=3, tileable=True, offset=(256, 128), device=dev)
    np.testing.assert_array_equal(a, b)
    # any other scale: cells per image are rounded (300/37 -> 8) and the wrap holds to the
    # float rounding of the coordinates: |x| < 40 lattice units, ulp/2 < 2.4e-6, slope of
    # normalised noise < 4 per unit -> < 1e-5
    c = N.perlin((100, 300), 37.0, octaves=2, tileable=True, seed=5, device=dev)
    d = N.perlin((100, 300), 37.0, octaves=2, tileable=True, seed=5, offset=(300, 0), device=dev)
    assert np.abs(c - d).max() < 1e-5
    # the seam is no rougher than the interior
    seam = np.abs(c[:, 0] - c[:, -1]).max()
    inner = np.abs(np.diff(c, axis=1)).max()
    assert seam <= inner * 1.01
    # not tileable: shifting by the image size gives other noise
    e = N.perlin((100, 300), 37.0, device=dev)
    f = N.perlin((100, 300), 37.0, offset=(300, 0), device=dev)
    assert np.abs(e - f).max() > 0.1


def test_slice_matches_reference(dev):
    out = N.improved_noise_slice((60, 90), 12.0, 5.3, offset=(2.0, -4.0), device=dev)
    xs = R.pixel_coords(90, 1 / 12.0, 2.0).astype(np.float64)
    ys = R.pixel_coords(60, 1 / 12.0, -4.0).astype(np.float64)
    ref = R.improved_noise(xs[None, :], ys[:, None], 5.3)
    assert np.abs(out - ref).max() < 2e-6


def test_bad_parameters(dev):
    for kw in (dict(scale=0), dict(scale=8, octaves=0), dict(scale=8, octaves=17),
               dict(scale=8, gain=0)):
        with pytest.raises(UsageError):
            N.perlin((8, 8), device=dev, **kw)
    with pytest.raises(UsageError):
        N.perlin((0, 8), 4, device=dev)


def test_device_image_output(dev):
    d = N.perlin((32, 48), 8.0, to_device=True, device=dev)
    assert isinstance(d, gpgpu_fx.DeviceImage)
    np.testing.assert_array_equal(d.to_numpy(), N.perlin((32, 48), 8.0, device=dev))


def test_registered_as_generators():
    from gpgpu_fx.registry import get

    for name in ("perlin", "dynamic_noise"):
        spec = get(name)
        assert spec.inputs == ()
        assert {"shape", "scale", "seed", "octaves"} <= set(spec.params)


# -- dynamic noise --------------------------------------------------------------------------
def test_dynamic_table_kernel_matches_reference(dev):
    dn = N.DynamicNoise((32, 32), 8.0, seed=77, device=dev)
    t = R.initial_table(77)
    np.testing.assert_array_equal(dn.table, t)
    for k in range(37):
        t = R.step_table(t, 77, k)
    dn.step(30).step(7)
    np.testing.assert_array_equal(dn.table, t)
    ref = R.perlin((32, 32), 8.0, seed=77, table=t)
    assert np.abs(dn.image() - ref).max() < 2e-6


def test_dynamic_sample_points_match_reference(dev):
    dn = N.DynamicNoise((8, 8), 4.0, seed=3, device=dev).step(17)
    rng = np.random.default_rng(0)
    x = rng.uniform(-300, 300, 50000).astype(np.float32)
    y = rng.uniform(-300, 300, 50000).astype(np.float32)
    out = dn.sample(x, y)
    assert out.shape == x.shape and out.dtype == np.float32
    assert np.abs(out - R.noise2(x, y, R.permutation(3), dn.table)).max() < 2e-6
    # the image is the same noise at pixel centres
    xs = R.pixel_coords(8, 0.25, 0.0)
    img = dn.image()
    np.testing.assert_allclose(dn.sample(xs[None, :], xs[:, None]), img, atol=2e-6)
    assert dn.sample([], []).shape == (0,)


def test_dynamic_walk_properties(dev):
    dn = N.DynamicNoise((8, 8), 4.0, seed=3, device=dev)
    prev = dn.state
    moved = 0
    steps = 600
    for _ in range(steps):
        cur = dn.step().state
        s0, s1 = prev.scale.astype(int), cur.scale.astype(int)
        assert s1.min() >= 0 and s1.max() <= 7
        assert np.abs(s1 - s0).max() <= 1
        # walking 0..7..0: turns down at 7, up at 0; moves only along its change direction
        assert np.all(cur.down[s1 == 7] == 1) and np.all(cur.down[s1 == 0] == 0)
        step = s1 - s0
        assert np.all(step[(step != 0) & (prev.down == 1)] == -1)
        assert np.all(step[(step != 0) & (prev.down == 0)] == 1)
        # a direction changes only while the scale is 0 (where the gradient is invisible)
        changed = cur.direction != prev.direction
        assert np.all(s1[changed] == 0)
        moved += int((step != 0).sum())
        prev = cur
    # the coin is fair: about half the entries move per step
    assert 0.45 < moved / (steps * 256) < 0.55
    # and directions do get re-chosen
    assert dn.state.direction.tolist() != R.table_fields(R.initial_table(3))[2].tolist()


def test_dynamic_same_seed_same_frames(dev):
    a = N.DynamicNoise((48, 64), 10.0, seed=5, octaves=2, device=dev)
    b = N.DynamicNoise((48, 64), 10.0, seed=5, octaves=2, device=dev)
    c = N.DynamicNoise((48, 64), 10.0, seed=6, octaves=2, device=dev)
    frames_a = [a.step().image() for _ in range(5)]
    b.step(5)
    np.testing.assert_array_equal(b.image(), frames_a[-1])
    assert np.abs(c.step(5).image() - frames_a[-1]).max() > 0.05
    np.testing.assert_array_equal(
        N.dynamic_noise((48, 64), 10.0, frame=5, seed=5, octaves=2, device=dev), frames_a[-1])


def test_dynamic_change_per_step_is_bounded(dev):
    """Each gradient's scale moves at most 1/7 of full length per step, so no pixel of
    the normalised noise moves by more than 1/7 (the bound is the true maximum)."""
    dn = N.DynamicNoise((96, 96), 6.0, seed=2, octaves=2, device=dev)
    prev = dn.image()
    biggest = 0.0
    for _ in range(40):
        cur = dn.step().image()
        d = float(np.abs(cur - prev).max())
        assert d <= 1 / 7 + 1e-6
        biggest = max(biggest, d)
        prev = cur
    assert biggest > 0.01  # it moves


def test_dynamic_bad_use(dev):
    dn = N.DynamicNoise((8, 8), 4.0, device=dev)
    with pytest.raises(UsageError):
        dn.step(-1)
    with pytest.raises(UsageError):
        dn.table = np.zeros(10, np.uint8)


# -- CLI ------------------------------------------------------------------------------------
def test_cli_noise_and_frames(tmp_path):
    from gpgpu_fx.cli.main import main
    from gpgpu_fx.io import read_image

    out = tmp_path / "n.png"
    assert main(["noise", "-o", str(out), "--size", "64x40", "--scale", "8", "--octaves", "2",
                 "--tileable", "--seed", "1"]) == 0
    img = read_image(out)
    assert img.shape[:2] == (40, 64) and img.dtype == np.uint8
    ref = (N.perlin((40, 64), 8.0, octaves=2, seed=1, tileable=True) + 1) * 0.5
    assert np.abs(np.asarray(img, np.float64).reshape(40, 64) - ref * 255).max() <= 0.5 + 1e-3
    pattern = str(tmp_path / "seq" / "noise.#.png")  # oiiotool: # = 4 digits
    assert main(["noise", "--dynamic", "-o", pattern, "--frames", "1-3", "--size", "16x16"]) == 0
    names = sorted(p.name for p in (tmp_path / "seq").iterdir())
    assert names == ["noise.0001.png", "noise.0002.png", "noise.0003.png"]
    # a stepped range: frame N is the table after N steps, whatever frames come before
    exr = str(tmp_path / "ex" / "n.%03d.exr")
    assert main(["noise", "--dynamic", "-o", exr, "--frames", "2-6x4", "--size", "24x16",
                 "--seed", "4", "--raw"]) == 0
    frame6 = read_image(tmp_path / "ex" / "n.006.exr")
    want = N.DynamicNoise((16, 24), 32.0, seed=4).step(6).image()
    np.testing.assert_array_equal(np.asarray(frame6, np.float32).reshape(16, 24), want)
    assert main(["noise", "--dynamic", "-o", str(tmp_path / "x.png")]) == 2
    assert main(["noise", "--dynamic", "-o", pattern, "--frames", "abc"]) == 2


# -- refused inputs (no silent inf/NaN images) -------------------------------------------
@pytest.mark.parametrize("kw", [dict(offset=(1e12, 0)), dict(offset=(np.nan, 0)),
                                dict(offset=(0, np.inf)), dict(lacunarity=np.inf, octaves=2),
                                dict(gain=np.inf, octaves=2), dict(gain=np.nan, octaves=2),
                                dict(scale=1e-30), dict(scale=np.inf), dict(scale=np.nan),
                                dict(gain=1e300, octaves=16),
                                dict(lacunarity=1e6, octaves=4), dict(octaves=2.5)])
def test_perlin_refuses_what_float32_cannot_hold(dev, kw):
    args = dict(scale=8.0)
    args.update(kw)
    with pytest.raises(UsageError):
        N.perlin((16, 16), device=dev, **args)
    with pytest.raises(UsageError):
        N.DynamicNoise((16, 16), device=dev, **args)


def test_perlin_far_but_valid_offset_is_finite(dev):
    img = N.perlin((8, 8), 8.0, offset=(1e6, -1e6), octaves=3, device=dev)
    assert np.isfinite(img).all() and np.abs(img).max() <= 1.0


@pytest.mark.parametrize("v", [2.0**63, -2.0**62, 1e30, 1e300, np.inf, -np.inf, np.nan])
def test_improved_noise_refuses_beyond_its_range(dev, v):
    with pytest.raises(UsageError):
        N.improved_noise(v, 0.5, 0.5, device=dev)
    with pytest.raises(UsageError):
        N.improved_noise(np.array([0.5, v]), 0.5, 0.5, precision="float", device=dev)


def test_improved_noise_just_inside_its_range(dev):
    v = 2.0**62 - 2.0**10
    assert np.isfinite(N.improved_noise(v, 0.5, 0.5, device=dev))


@pytest.mark.parametrize("argv", [["--offset=1e12,0"], ["--offset=nan,0"], ["--lacunarity", "inf"],
                                  ["--gain", "inf"], ["--scale", "1e-30"]])
def test_cli_noise_refuses_non_finite_settings(tmp_path, capsys, argv):
    from gpgpu_fx.cli.main import main

    out = tmp_path / "n.exr"
    assert main(["noise", "-o", str(out), "--size", "16x16", "--octaves", "3", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gpgpu-fx: error:")
    assert not out.exists()


@pytest.mark.parametrize("frames", ["1.5-3", "2.5", "1-2x0.5"])
def test_cli_noise_refuses_fractional_frames(tmp_path, frames):
    from gpgpu_fx.cli.main import main

    pattern = str(tmp_path / "n.####.png")
    assert main(["noise", "--dynamic", "-o", pattern, "--frames", frames, "--size", "8x8"]) == 2
    assert not list(tmp_path.iterdir())


def test_references_are_plain_numpy():
    """The numpy references import no effect module and no OpenCL."""
    import subprocess
    import sys

    code = ("import sys; import gpgpu_fx.reference.noise, gpgpu_fx.reference.cellular; "
            "bad = [m for m in sys.modules if m.startswith(('gpgpu_fx.effects', 'pyopencl'))]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
