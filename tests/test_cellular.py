"""Cellular textures: exact search vs brute force, the measured 3x3 flaw and its provable
bound, tiling, determinism, and the feature points against an independent KD-tree."""

from __future__ import annotations

import numpy as np
import pytest

import gpgpu_fx
from gpgpu_fx.effects.cellular import cellular, cellular_at, cellular_points, device_offsets
from gpgpu_fx.errors import UsageError
from gpgpu_fx.image import DeviceImage
from gpgpu_fx.reference import cellular as ref

METRICS = ("euclidean", "manhattan", "chebyshev")
FEATURES = ("f1", "f2", "f2-f1")
CELLS = (6, 6)
SEEDS = (11, 12, 13, 14)
PER_SEED = 250_000  # 4 seeds x 250k = 10^6 samples per metric and feature


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(5)
    return [(rng.random((PER_SEED, 2)) * CELLS).astype(np.float32) for _ in SEEDS]


def _mismatches(samples, feature, metric, search, jitter=1.0, cells=CELLS):
    n = 0
    for seed, s in zip(SEEDS, samples):
        b = cellular_at(s, cells, feature, metric, jitter, "brute", seed=seed)
        v = cellular_at(s, cells, feature, metric, jitter, search, seed=seed)
        n += int((v != b).sum())
    return n


@pytest.mark.parametrize("metric", METRICS)
def test_exact_equals_brute_on_a_million_samples(samples, metric):
    """Zero mismatches (bit for bit) at full jitter, every feature; the same samples hold
    cases 3x3 gets wrong where 3x3 is not provably exact, so the test has teeth."""
    for feature in FEATURES:
        wrong_3x3 = 0
        for seed, s in zip(SEEDS, samples):
            b = cellular_at(s, CELLS, feature, metric, 1.0, "brute", seed=seed)
            e = cellular_at(s, CELLS, feature, metric, 1.0, "exact", seed=seed)
            assert np.array_equal(e, b), (metric, feature, int((e != b).sum()))
            if feature != "f1":
                wrong_3x3 += int((cellular_at(s, CELLS, feature, metric, 1.0, "3x3", seed=seed) != b).sum())
        if feature != "f1" and metric != "chebyshev":
            assert wrong_3x3 > 0, (metric, feature)


@pytest.mark.parametrize("metric", METRICS)
def test_exact_equals_brute_not_tileable(metric):
    """Unbounded cell indices (negative ones too), samples inside and around the domain."""
    rng = np.random.default_rng(6)
    s = (rng.random((200_000, 2)) * 10 - 2).astype(np.float32)  # [-2, 8) on 6 x 6 cells
    for feature in ("f1", "f2"):
        b = cellular_at(s, CELLS, feature, metric, 1.0, "brute", tileable=False, seed=3)
        e = cellular_at(s, CELLS, feature, metric, 1.0, "exact", tileable=False, seed=3)
        assert np.array_equal(e, b), (metric, feature)


def test_brute_matches_numpy_reference_bit_for_bit():
    rng = np.random.default_rng(2)
    s = (rng.random((3000, 2)) * (5, 3)).astype(np.float32)
    for metric in METRICS:
        for feature in FEATURES:
            for tile in ((True, False) if feature == "f2-f1" else (True,)):
                got = cellular_at(s, (5, 3), feature, metric, 0.9, "brute", tileable=tile, seed=4)
                want = ref.cellular_at(s, (5, 3), feature, metric, 0.9, tileable=tile, seed=4)
                assert np.array_equal(got, want), (metric, feature, tile)


def _corner_samples(n, cells, rng):
    """Samples within 0.15 of a cell corner, where 3x3 fails first."""
    c = rng.integers(0, cells[0], (n, 2)).astype(np.float32)
    c[:, 1] = rng.integers(0, cells[1], n)
    d = (rng.random((n, 2)) * 0.3 - 0.15).astype(np.float32)
    return np.mod(c + d, np.array(cells, np.float32)).astype(np.float32)


def test_3x3_flaw_is_measured_at_full_jitter():
    """3x3 against exact (itself checked against brute force above) on many cells, so
    many point configurations: wrong results at full jitter except where provably exact."""
    rng = np.random.default_rng(9)
    cells = (128, 128)
    s = _corner_samples(1_000_000, cells, rng)
    for metric in METRICS:
        for feature in ("f1", "f2"):
            e = cellular_at(s, cells, feature, metric, 1.0, "exact", seed=3)
            wrong = int((cellular_at(s, cells, feature, metric, 1.0, "3x3", seed=3) != e).sum())
            if metric == "chebyshev":
                assert wrong == 0  # provably exact at every jitter (module notes)
            else:
                assert wrong > 0, (metric, feature)


def test_provable_3x3_thresholds():
    """The worst-case analysis gives the documented thresholds ..."""
    assert ref.critical_jitter("euclidean", "f1") == pytest.approx(2 / 3, abs=2e-5)
    assert ref.critical_jitter("euclidean", "f2") == pytest.approx(2 / 3, abs=2e-5)
    assert ref.critical_jitter("manhattan", "f1") == pytest.approx(1 / 2, abs=2e-5)
    assert ref.critical_jitter("manhattan", "f2-f1") == pytest.approx(1 / 2, abs=2e-5)
    assert ref.critical_jitter("chebyshev", "f2-f1") == 1.0
    # the analytic corner case: own point vs ring cell (2, 0) at s = (1, 1), h = 1/3
    h = 1 / 3
    assert 2 * (0.5 + h) ** 2 == pytest.approx((1.5 - h) ** 2 + (0.5 - h) ** 2)
    assert ref.worst_margin(h + 0.01, "euclidean", "f1") < 0 < ref.worst_margin(h - 0.01, "euclidean", "f1") + 1e-12
    # the article's disk form: radius (sqrt(2.5) - sqrt(0.5)) / 2, worst at a corner
    for feature in ("f1", "f2"):
        m, s = ref.disk_margin(feature)
        assert m / 2 == pytest.approx((np.sqrt(2.5) - np.sqrt(0.5)) / 2, abs=1e-12)
        assert m / 2 == pytest.approx(0.437, abs=5e-4)
        assert s[0] in (0.0, 1.0) and s[1] in (0.0, 1.0)


@pytest.mark.parametrize("metric,jitter", [("euclidean", 2 / 3 - 1e-3), ("manhattan", 0.5 - 1e-3),
                                           ("chebyshev", 1.0)])
def test_3x3_is_exact_below_the_threshold(metric, jitter):
    """... and the kernels agree: 3x3 == brute there on a small domain, and 3x3 == exact
    on many cells, on samples near cell corners, where 3x3 fails first."""
    rng = np.random.default_rng(4)
    small, big = (12, 12), (128, 128)
    s_small = _corner_samples(100_000, small, rng)
    s_big = _corner_samples(1_000_000, big, rng)
    for feature in ("f1", "f2"):
        b = cellular_at(s_small, small, feature, metric, jitter, "brute", seed=8)
        assert np.array_equal(cellular_at(s_small, small, feature, metric, jitter, "3x3", seed=8), b)
        e = cellular_at(s_big, big, feature, metric, jitter, "exact", seed=8)
        assert np.array_equal(cellular_at(s_big, big, feature, metric, jitter, "3x3", seed=8), e)


@pytest.mark.parametrize("metric", ["euclidean", "chebyshev"])
def test_5x5_exact_where_provable(samples, metric):
    assert _mismatches(samples[:2], "f2", metric, "5x5") == 0


def test_points_are_the_kernels_bit_for_bit():
    for cells, jitter, seed in (((7, 5), 1.0, 0), ((3, 9), 0.37, 123456789), (1, 0.0, -1)):
        dev = device_offsets(cells, jitter, seed)
        pts = cellular_points(cells, jitter, seed)
        cx = cells if isinstance(cells, int) else cells[0]
        iy, ix = np.divmod(np.arange(len(pts)), cx)
        host = (pts - np.stack([ix, iy], -1)).astype(np.float32)
        assert np.array_equal(dev.view(np.uint32), host.view(np.uint32))
        assert np.all((pts - np.stack([ix, iy], -1)) >= 0.5 - jitter / 2 - 1e-7)
        assert np.all((pts - np.stack([ix, iy], -1)) <= 0.5 + jitter / 2 + 1e-7)


@pytest.mark.parametrize("metric,p", [("euclidean", 2), ("manhattan", 1), ("chebyshev", np.inf)])
def test_texture_matches_kdtree_on_cellular_points(metric, p):
    """An independent nearest-neighbour search (scipy cKDTree) on the exposed points,
    copied to the 8 neighbouring periods for tiling, gives the texture's F1 and F2."""
    from scipy.spatial import cKDTree

    cells, shape = (5, 4), (60, 75)
    pts = cellular_points(cells, 1.0, seed=21)
    tiles = [pts + (dx * cells[0], dy * cells[1]) for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
    tree = cKDTree(np.concatenate(tiles))
    centres = ref.pixel_centres(shape, cells).astype(np.float64)
    dist, _ = tree.query(centres, k=2, p=p)
    f1 = cellular(shape, cells, "f1", metric, seed=21, normalize=False)
    f2 = cellular(shape, cells, "f2", metric, seed=21, normalize=False)
    np.testing.assert_allclose(f1.ravel(), dist[:, 0], rtol=0, atol=2e-6)
    np.testing.assert_allclose(f2.ravel(), dist[:, 1], rtol=0, atol=2e-6)


def test_texture_matches_reference_and_point_evaluation():
    shape, cells = (48, 80), (5, 3)
    for feature in FEATURES:
        raw = cellular(shape, cells, feature, "euclidean", 0.8, seed=6, normalize=False)
        assert np.array_equal(raw, ref.cellular(shape, cells, feature, "euclidean", 0.8,
                                                seed=6, normalize=False))
        pts = cellular_at(ref.pixel_centres(shape, cells), cells, feature, "euclidean", 0.8, seed=6)
        assert np.array_equal(raw.ravel(), pts)  # grid and point kernels, different layouts
        norm = cellular(shape, cells, feature, "euclidean", 0.8, seed=6)
        want = ref.cellular(shape, cells, feature, "euclidean", 0.8, seed=6)
        assert np.array_equal(norm, want)
        assert norm.min() == 0.0 and norm.max() == 1.0


def test_tileable_wraps_bit_exactly():
    # power-of-two sizes: pixel centres shifted by a period stay exact in float32
    shape, cells = (64, 128), (8, 4)
    for search in ("exact", "3x3", "brute"):
        tex = cellular(shape, cells, "f2-f1", "manhattan", search=search, seed=2, normalize=False)
        c = ref.pixel_centres(shape, cells)
        for shift in ((8, 0), (0, 4), (-8, -4), (16, 12)):
            moved = cellular_at(c + np.array(shift, np.float32), cells, "f2-f1", "manhattan",
                                search=search, seed=2)
            assert np.array_equal(moved, tex.ravel()), (search, shift)
    # the texture continues across its own edge: column W would be column 0 again
    edge = np.stack([np.full(64, cells[0] + 0.5 * cells[0] / 128, np.float32),
                     c[::128, 1]], -1).astype(np.float32)
    assert np.array_equal(cellular_at(edge, cells, "f1", seed=2), cellular(shape, cells, seed=2,
                                                                           normalize=False)[:, 0])
    # not tileable: no such period
    a = cellular_at(c, cells, "f1", tileable=False, seed=2)
    b = cellular_at(c + np.array((8, 0), np.float32), cells, "f1", tileable=False, seed=2)
    assert not np.array_equal(a, b)


def test_deterministic_and_seeded(monkeypatch):
    import gpgpu_fx.effects.cellular as mod

    a = cellular((40, 50), 4, "f2", seed=7)
    b = cellular((40, 50), 4, "f2", seed=7)
    assert np.array_equal(a.view(np.uint32), b.view(np.uint32))
    # whatever the work split: a pixel per work-item (the GPU layout), whole rows, pieces
    base = {s: cellular((40, 50), 4, "f2", seed=7, search=s) for s in ("exact", "3x3")}
    for layout in (lambda w, h, d: ((w, h), (8, 2), 1), lambda w, h, d: ((1, h), (1, 1), w),
                   lambda w, h, d: ((7, h), (1, 4), -(-w // 7))):
        monkeypatch.setattr(mod, "_grid_layout", layout)
        for search in ("exact", "3x3"):
            c = cellular((40, 50), 4, "f2", seed=7, search=search)
            assert np.array_equal(c.view(np.uint32), base[search].view(np.uint32))
    assert not np.array_equal(a, cellular((40, 50), 4, "f2", seed=8))
    # a single cell, jitter 0: the distance to the centre of every (periodic) cell
    g = cellular((4, 4), 1, "f1", jitter=0.0, normalize=False)
    c = (np.arange(4) + 0.5) / 4
    want = np.hypot(*np.meshgrid(c - 0.5, c - 0.5)).astype(np.float32)
    np.testing.assert_allclose(g, want, atol=1e-7)


def test_public_api_registry_and_device_output():
    assert gpgpu_fx.cellular is cellular and gpgpu_fx.cellular_points is cellular_points
    from gpgpu_fx import registry

    spec = registry.get("cellular")
    assert spec.inputs == () and "cells" in spec.params and "device" not in spec.params
    img = cellular((16, 24), (3, 2), to_device=True)
    assert isinstance(img, DeviceImage) and img.shape == (16, 24) and img.dtype == np.float32
    assert np.array_equal(img.to_numpy(), cellular((16, 24), (3, 2)))


@pytest.mark.parametrize("kwargs", [dict(feature="f3"), dict(metric="l2"), dict(search="7x7"),
                                    dict(jitter=1.5), dict(jitter=-0.1), dict(cells=0),
                                    dict(cells=(2, 0)), dict(cells="x"), dict(shape=(0, 4))])
def test_bad_parameters_are_usage_errors(kwargs):
    args = dict(shape=(8, 8), cells=2)
    args.update(kwargs)
    with pytest.raises(UsageError):
        cellular(**args)


def test_cli_cellular(tmp_path):
    from gpgpu_fx.cli.main import main
    from gpgpu_fx.io import read_image

    png, exr = tmp_path / "c.png", tmp_path / "c.exr"
    assert main(["cellular", "-o", str(png), "--size", "64x32", "--cells", "4x2",
                 "--feature", "f2-f1", "--metric", "manhattan", "--seed", "1"]) == 0
    img = read_image(png)
    want = cellular((32, 64), (4, 2), "f2-f1", "manhattan", seed=1)
    assert img.dtype == np.uint8 and img.min() == 0 and img.max() == 255
    assert np.abs(img.astype(int) - np.round(want * 255)).max() <= 1
    assert main(["cellular", "-o", str(exr), "--size", "16x16", "--cells", "2", "--raw"]) == 0
    assert np.array_equal(read_image(exr), cellular((16, 16), 2, normalize=False))
    assert main(["cellular", "-o", str(png), "--jitter", "2"]) == 2
    assert main(["cellular", "-o", str(png), "--raw"]) == 2


# -- more return types and 3D cellular ----------------------------------------------------
NEW_FEATURES = ("f1+f2", "f1*f2", "f1/f2", "cell")


@pytest.mark.parametrize("feature", NEW_FEATURES)
def test_new_return_types_exact_brute_and_reference(feature):
    rng = np.random.default_rng(8)
    s = (rng.random((100_000, 2)) * (5, 4)).astype(np.float32)
    for metric in ("euclidean", "manhattan"):
        b = cellular_at(s, (5, 4), feature, metric, 1.0, "brute", seed=3)
        assert np.array_equal(cellular_at(s, (5, 4), feature, metric, 1.0, "exact", seed=3), b)
        few = s[:3000]
        assert np.array_equal(b[:3000], ref.cellular_at(few, (5, 4), feature, metric, 1.0, seed=3))


def test_return_types_are_what_they_say():
    shape, cells = (40, 56), (4, 3)
    f1, f2 = (cellular(shape, cells, f, normalize=False, seed=5) for f in ("f1", "f2"))
    np.testing.assert_allclose(cellular(shape, cells, "f1+f2", normalize=False, seed=5), f1 + f2,
                               rtol=1e-6)
    np.testing.assert_allclose(cellular(shape, cells, "f1*f2", normalize=False, seed=5), f1 * f2,
                               rtol=1e-6)
    np.testing.assert_allclose(cellular(shape, cells, "f1/f2", normalize=False, seed=5), f1 / f2,
                               rtol=1e-6)
    cell = cellular(shape, cells, "cell", normalize=False, seed=5)
    # one value per Voronoi cell: as many distinct values as cells, in [-1, 1)
    assert len(np.unique(cell)) == cells[0] * cells[1]
    assert cell.min() >= -1 and cell.max() < 1


@pytest.mark.parametrize("metric", METRICS)
def test_exact_3d_equals_brute(metric):
    """3D exact search at full jitter equals brute force bit for bit (the benchmark checks
    10^6 samples); 3x3x3 does not where it cannot be exact (teeth)."""
    rng = np.random.default_rng(11)
    s = (rng.random((60_000, 3)) * 4).astype(np.float32)
    wrong_box = 0
    for feature in ("f1", "f2", "cell"):
        b = gpgpu_fx.effects.cellular.cellular3_at(s, 4, feature, metric, 1.0, "brute", seed=2)
        e = gpgpu_fx.effects.cellular.cellular3_at(s, 4, feature, metric, 1.0, "exact", seed=2)
        assert np.array_equal(e, b), (metric, feature, int((e != b).sum()))
        box = gpgpu_fx.effects.cellular.cellular3_at(s, 4, feature, metric, 1.0, "3x3", seed=2)
        wrong_box += int((box != b).sum())
    if metric == "manhattan":
        assert wrong_box > 0


def test_3d_brute_matches_numpy_reference_and_tiles():
    from gpgpu_fx.effects.cellular import cellular3_at, cellular_volume

    rng = np.random.default_rng(12)
    s = (rng.random((2000, 3)) * (3, 4, 2)).astype(np.float32)
    for metric in METRICS:
        for feature in ("f1", "f2-f1", "cell"):
            got = cellular3_at(s, (3, 4, 2), feature, metric, 0.8, "brute", seed=6)
            want = ref.cellular3_at(s, (3, 4, 2), feature, metric, 0.8, seed=6)
            assert np.array_equal(got, want), (metric, feature)
    # samples on a 2^-10 grid: shifting them by a period is exact, so the wrap is bit-exact
    q = (np.round(s * 1024) / 1024).astype(np.float32)
    moved = cellular3_at(q + np.array([3, -4, 6], np.float32), (3, 4, 2), "f1", seed=6)
    assert np.array_equal(moved, cellular3_at(q, (3, 4, 2), "f1", seed=6))
    vol = cellular_volume((4, 6, 8), (2, 3, 4), feature="f1", seed=1)
    assert vol.shape == (4, 6, 8) and vol.dtype == np.float32 and vol.min() >= 0
    with pytest.raises(UsageError):
        cellular3_at(np.zeros((3, 2)), 4)
    with pytest.raises(UsageError):
        cellular3_at(np.full((3, 3), np.nan), 4)
