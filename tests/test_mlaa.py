"""MLAA kernels against analytic trapezoid areas, the numpy reference and properties."""

from __future__ import annotations

import numpy as np
import pytest

import gpgpu_fx
from gpgpu_fx import quality
from gpgpu_fx.bench.mlaa import pan_changes
from gpgpu_fx.effects.mlaa import planes, transpose_flags
from gpgpu_fx.errors import UsageError
from gpgpu_fx.image import DeviceImage
from gpgpu_fx.reference import mlaa as ref
from gpgpu_fx.scenes import shapes2d

W = 40
BLACK, WHITE = 0, 255


def profile_image(top: list[int], h: int = 20) -> np.ndarray:
    """Gray RGBA image, white where row >= top[x] (a silhouette given column by column)."""
    img = np.zeros((h, len(top), 4), np.uint8)
    img[..., 3] = 255
    for x, t in enumerate(top):
        img[t:, x, :3] = WHITE
    return img


def areas(h_of_x, x_lo: int, x_hi: int, n: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """(positive, negative) integral of h over each pixel column in [x_lo, x_hi), by fine
    midpoint sampling: independent of the kernels' closed-form trapezoids."""
    pos, neg = [], []
    for x in range(x_lo, x_hi):
        s = x + (np.arange(n) + 0.5) / n
        v = h_of_x(s)
        pos.append(np.clip(v, 0, None).mean())
        neg.append(np.clip(-v, 0, None).mean())
    return np.array(pos), np.array(neg)


def polyline(points):
    xs, ys = zip(*points)
    return lambda s: np.interp(s, xs, ys)


def _close(w8: np.ndarray, expected: np.ndarray) -> None:
    # weights are in 1/255; "within 1/255" of the analytic area
    assert np.abs(w8.astype(np.float64) / 255.0 - expected).max() <= 1.0 / 255.0 + 1e-12


# -- shapes against analytic trapezoid areas ----------------------------------------------

def test_l_shape():
    # silhouette steps up at x = 4 and runs straight to the border: an L from the
    # midpoint of the crossing edge (height +0.5 at x = 4) to the run's far end
    top = [7] * 4 + [8] * (W - 4)
    p = planes(profile_image(top), refine=False, mode="article")
    pos, neg = areas(polyline([(4, 0.5), (W, 0.0)]), 4, W)
    _close(p["wd"][7, 4:], pos)  # row 7 above the edge takes white from below
    _close(p["wu"][8, 4:], neg)
    assert p["wu"][8, 4:].max() == 0


def test_z_shape():
    top = [7] * 4 + [8] * 8 + [9] * (W - 12)
    p = planes(profile_image(top), refine=False, mode="article")
    pos, neg = areas(polyline([(4, 0.5), (12, -0.5)]), 4, 12)
    _close(p["wd"][7, 4:12], pos)
    _close(p["wu"][8, 4:12], neg)


def test_u_shape():
    top = [7] * 4 + [8] * 9 + [7] * (W - 13)
    p = planes(profile_image(top), refine=False, mode="article")
    # two L's meeting on the edge line at the midpoint x = 8.5 (odd length)
    pos, neg = areas(polyline([(4, 0.5), (8.5, 0.0), (13, 0.5)]), 4, 13)
    _close(p["wd"][7, 4:13], pos)
    assert neg.max() == 0 and p["wu"][8, 4:13].max() == 0


@pytest.mark.parametrize("mode", ["article", "fit"])
@pytest.mark.parametrize("run", [1, 2, 3, 5, 8, 13])
def test_staircase_known_slope(run, mode):
    # a staircase of slope 1/run: the reconstructed silhouette is the straight line
    # through the step midpoints, y = 2.5 + x / run (y down, pixel-centre rows); the fit
    # through four steps of a regular staircase is the same line
    n = 6 * run
    top = [3 + x // run for x in range(n)]
    img = profile_image(top, h=3 + n // run + 3)
    p = planes(img, refine=False, mode=mode)
    for k in range(1, n // run - 1):  # interior runs (the first and last touch the border)
        y_edge = 3 + k
        lo, hi = k * run, (k + 1) * run
        pos, neg = areas(lambda s: y_edge - (2.5 + s / run), lo, hi)
        _close(p["wd"][y_edge - 1, lo:hi], pos)
        _close(p["wu"][y_edge, lo:hi], neg)


@pytest.mark.parametrize("mode", ["article", "fit"])
def test_vertical_staircase_is_the_transposed_one(mode):
    top = [3 + x // 4 for x in range(24)]
    img = profile_image(top, h=12)
    p = planes(img, refine=False, mode=mode)
    pt = planes(np.ascontiguousarray(img.transpose(1, 0, 2)), refine=False, mode=mode)
    assert np.array_equal(pt["wr"], p["wd"].T) and np.array_equal(pt["wl"], p["wu"].T)
    assert np.array_equal(pt["wd"], p["wr"].T) and np.array_equal(pt["wu"], p["wl"].T)


def test_line_end():
    # a 1 px bar on rows 8 for x in [6, 26): each long edge is a U (both ends step
    # toward the bar's row), so the bar's ends fade toward the background
    img = np.zeros((16, W, 4), np.uint8)
    img[..., 3] = 255
    img[8, 6:26, :3] = WHITE
    p = planes(img, refine=False, mode="article")
    # top edge (line 7): the silhouette dips into row 8: the bar takes black from above
    pos, neg = areas(polyline([(6, -0.5), (16, 0.0), (26, -0.5)]), 6, 26)
    _close(p["wu"][8, 6:26], neg)
    # bottom edge (line 8): rises into row 8: the bar takes black from below
    pos, neg = areas(polyline([(6, 0.5), (16, 0.0), (26, 0.5)]), 6, 26)
    _close(p["wd"][8, 6:26], pos)
    out = gpgpu_fx.mlaa(img, refine=False, mode="article")
    assert out[8, 6, 0] < 160 and out[8, 16, 0] >= 240  # ends darkened, middle nearly kept


def test_t_junction_keeps_edges_straight():
    # a horizontal edge ending on a vertical one that crosses both of its rows: the
    # crossing edges on both rows make the end a T, so nothing is blended
    img = np.zeros((16, 32, 4), np.uint8)
    img[..., 3] = 255
    img[8:, :16, 0] = 255  # red below, black above, left half
    img[:, 16:, 2] = 255   # blue right half, full height
    p = planes(img)
    assert p["flags"][7, :16].tolist() == [1] * 15 + [3]
    assert max(p[k].max() for k in ("wd", "wu", "wr", "wl")) == 0
    assert np.array_equal(gpgpu_fx.mlaa(img), img)


@pytest.mark.parametrize("axis", [0, 1])
def test_pure_horizontal_or_vertical_edges_unchanged(axis):
    img = np.zeros((24, 32, 4), np.uint8)
    img[..., 3] = 255
    if axis == 0:
        img[11:, :, :3] = (200, 100, 30)
    else:
        img[:, 13:, :3] = (200, 100, 30)
    assert np.array_equal(gpgpu_fx.mlaa(img), img)
    f = img.astype(np.float32) / 255
    assert np.array_equal(gpgpu_fx.mlaa(f), f)


def test_max_search_limits_the_shape():
    # an L of length 36: with max_search 8 only pixels within 8 of the step see it, and
    # they see a straight edge 8 px beyond themselves
    top = [7] * 4 + [8] * (W - 4)
    img = profile_image(top)
    p = planes(img, refine=False, max_search=8, mode="article")
    assert p["wd"][7, 4 + 8:].max() == 0
    for x in range(4, 12):
        pos, _ = areas(polyline([(4, 0.5), (x + 9, 0.0)]), x, x + 1)
        _close(p["wd"][7, x:x + 1], pos)
    r = ref.mlaa(img, max_search=8, refine=False, mode="article")
    assert np.abs(gpgpu_fx.mlaa(img, max_search=8, refine=False, mode="article").astype(int) - r).max() <= 1


# -- kernel vs the numpy reference --------------------------------------------------------

def _scenes():
    rng = np.random.default_rng(3)
    sc = [s.aliased for s in shapes2d.shapes(48, quick=True)]
    noise = rng.integers(0, 256, (33, 37, 4), dtype=np.uint8)  # odd sizes: no alignment luck
    blocks = np.kron(rng.integers(0, 4, (9, 11)) * 80, np.ones((4, 3))).astype(np.uint8)
    return sc + [noise, np.dstack([blocks, blocks // 2, 255 - blocks, np.full_like(blocks, 255)])]


@pytest.mark.parametrize("mode", ["article", "fit"])
@pytest.mark.parametrize("edges", ["color", "luma"])
@pytest.mark.parametrize("refine", [False, True])
def test_kernel_matches_reference_uint8(edges, refine, mode):
    for img in _scenes():
        for ms in (4, 64):
            out = gpgpu_fx.mlaa(img, edges=edges, refine=refine, max_search=ms, mode=mode)
            r = ref.mlaa(img, edges=edges, refine=refine, max_search=ms, mode=mode)
            assert out.dtype == np.uint8 and out.shape == img.shape
            assert np.abs(out.astype(int) - r.astype(int)).max() <= 1


def _fit_cases():
    return [s.aliased for s in shapes2d.shapes(48)] + [s.aliased for s in shapes2d.validation(48)] + _scenes()


def test_fit_weights_match_reference():
    # the kernel's weight planes are the reference's to one 1/255 rounding step (float32
    # against float64 areas), and its blend is the reference's blend of those planes
    for img in _fit_cases():
        p = planes(img)
        w = ref.fit_weights(ref.discontinuities(img), ref.luma(img), 16)
        for k in ("wd", "wu", "wr", "wl"):
            assert np.abs(p[k].astype(int) - w[k]).max() <= 1, k
        mine = ref.blend(img, ref.select_weights({k: p[k] for k in ("wd", "wu", "wr", "wl")}))
        assert np.array_equal(gpgpu_fx.mlaa(img), mine)


@pytest.mark.parametrize("mode", ["article", "fit"])
@pytest.mark.parametrize("channels", [1, 3, 4])
def test_kernel_matches_reference_float_and_channels(channels, mode):
    for img in _scenes()[:3] + _scenes()[-1:]:
        f = (img[..., :channels].astype(np.float32) / 255.0) * 3.0  # HDR: values up to 3
        f = f[..., 0] if channels == 1 else np.ascontiguousarray(f)
        out = gpgpu_fx.mlaa(f, threshold=48, mode=mode)  # 48 on the display scale = 16/255 of the x3 data
        r = ref.mlaa(f, threshold=48, mode=mode)
        assert out.dtype == np.float32 and out.shape == f.shape
        assert np.abs(out - r).max() <= 3.0 / 255.0  # one weight step on a 0-3 range
        u8 = np.ascontiguousarray(img[..., :channels])
        u8 = u8[..., 0] if channels == 1 else u8
        assert np.abs(gpgpu_fx.mlaa(u8, mode=mode).astype(int) - ref.mlaa(u8, mode=mode).astype(int)).max() <= 1


def test_float_threshold_is_on_the_display_scale():
    img = np.zeros((8, 8, 3), np.float32)
    img[4:] = 15.5 / 255.0
    assert planes(img, threshold=16)["flags"].max() == 0
    img[4:] = 16.5 / 255.0
    assert planes(img, threshold=16)["flags"][3].tolist() == [1] * 8
    img[4:] = 5.0  # HDR values are not clipped: 4 -> 5 is still an edge
    img[:4] = 4.0
    assert planes(img, threshold=16)["flags"][3].tolist() == [1] * 8


def test_float16_and_device_images():
    img = shapes2d.shapes(32, quick=True)[0].aliased
    h = (img.astype(np.float32) / 255).astype(np.float16)
    out = gpgpu_fx.mlaa(h)
    assert out.dtype == np.float16
    d = DeviceImage.from_numpy(img)
    od = gpgpu_fx.mlaa(d)
    assert isinstance(od, DeviceImage) and np.array_equal(od.to_numpy(), gpgpu_fx.mlaa(img))


def test_depth_edges():
    rng = np.random.default_rng(5)
    img = rng.integers(0, 256, (24, 30, 4), dtype=np.uint8)  # colour noise: ignored
    z = np.full((24, 30), 10.0, np.float32)
    z[12:, 9:] = 5.0
    z[:3, :3] = np.inf  # background
    z[20:, :2] = 0.0
    p = planes(img, edges="depth", depth=z)
    assert np.array_equal(p["flags"], ref.discontinuities(img, edges="depth", depth=z))
    assert p["flags"][11, 9:].tolist() == [1] * 21 and p["flags"][12:, 8].tolist() == [2] * 12
    out = gpgpu_fx.mlaa(img, edges="depth", depth=z)
    assert np.abs(out.astype(int) - ref.mlaa(img, edges="depth", depth=z).astype(int)).max() <= 1
    with pytest.raises(UsageError):
        gpgpu_fx.mlaa(img, edges="depth")
    with pytest.raises(UsageError):
        gpgpu_fx.mlaa(img, depth=z)


def test_bad_parameters():
    img = np.zeros((8, 8, 4), np.uint8)
    for kw in ({"threshold": 0}, {"edges": "normal"}, {"max_search": 0}, {"vertical": "x"}, {"mode": "smaa"}):
        with pytest.raises(UsageError):
            gpgpu_fx.mlaa(img, **kw)
    with pytest.raises(UsageError):
        gpgpu_fx.mlaa(np.zeros((8, 8, 4), np.int32))


# -- the transposing optimisation: bit-exact --------------------------------------------

@pytest.mark.parametrize("mode", ["article", "fit"])
def test_vertical_pass_equals_transpose_horizontal_transpose_back(mode):
    for img in _scenes():
        for refine in (False, True):
            ps = {v: planes(img, refine=refine, max_search=6, vertical=v, mode=mode)
                  for v in ("direct", "transpose", "explicit")}
            for k in ("wr", "wl", "wd", "wu", "flags"):
                assert np.array_equal(ps["direct"][k], ps["transpose"][k]), k
                assert np.array_equal(ps["direct"][k], ps["explicit"][k]), k
            outs = [gpgpu_fx.mlaa(img, refine=refine, vertical=v, mode=mode) for v in ("direct", "transpose", "explicit")]
            assert np.array_equal(outs[0], outs[1]) and np.array_equal(outs[0], outs[2])


def test_transpose_kernel_gives_flags_of_transposed_image():
    for img in _scenes():
        p = planes(img)
        pt = planes(np.ascontiguousarray(img.transpose(1, 0, 2)))
        assert np.array_equal(transpose_flags(p["flags"]), pt["flags"])
        assert np.array_equal(ref.transpose_flags(p["flags"]), pt["flags"])
        assert np.array_equal(p["luma"].T, pt["luma"])


@pytest.mark.parametrize("mode", ["article", "fit"])
def test_mlaa_commutes_with_transpose(mode):
    for img in _scenes():
        t = np.ascontiguousarray(img.transpose(1, 0, 2))
        assert np.array_equal(gpgpu_fx.mlaa(t, mode=mode), gpgpu_fx.mlaa(img, mode=mode).transpose(1, 0, 2))


# -- debug view -------------------------------------------------------------------------

def test_show_edges_colours():
    img = np.full((10, 10, 4), 60, np.uint8)
    img[5:, 5:, :3] = 250  # a white block: edges along row 4 and column 4
    img[..., 3] = 77
    out = gpgpu_fx.mlaa(img, show_edges=True)
    assert out[4, 7].tolist() == [0, 255, 0, 77]   # horizontal: green
    assert out[7, 4].tolist() == [0, 0, 255, 77]   # vertical: blue
    assert out[4, 4].tolist() == [60, 60, 60, 77]  # the corner's diagonal neighbour: no flag
    assert out[2, 2].tolist() == img[2, 2].tolist() and out[8, 8].tolist() == img[8, 8].tolist()
    img2 = np.full((6, 6, 4), 0, np.uint8)
    img2[3, 3, :3] = 255  # (3, 2): right neighbour differs; (2, 3): bottom; (3, 3): both
    out2 = gpgpu_fx.mlaa(img2, show_edges=True)
    assert out2[3, 3, :3].tolist() == [255, 0, 0]
    assert out2[2, 3, :3].tolist() == [0, 255, 0] and out2[3, 2, :3].tolist() == [0, 0, 255]
    for img_ in _scenes():
        assert np.array_equal(gpgpu_fx.mlaa(img_, show_edges=True),
                              ref.mlaa(img_, show_edges_=True))
    f = img2.astype(np.float32) / 255
    assert gpgpu_fx.mlaa(f, show_edges=True)[3, 3, :3].tolist() == [1.0, 0.0, 0.0]
    g = gpgpu_fx.mlaa(img2[..., 0], show_edges=True)
    assert g.shape == (6, 6, 3) and g[3, 3].tolist() == [255, 0, 0]


# -- stability where MLAA fails -----------------------------------------------------------

def _away_from_edges(flags: np.ndarray) -> np.ndarray:
    """Pixels with no detected discontinuity on any of their four sides."""
    hf, vf = (flags & 1) > 0, (flags & 2) > 0
    near = hf | vf
    near[1:] |= hf[:-1]
    near[:, 1:] |= vf[:, :-1]
    return ~near


def _value_noise(h: int, w: int, cell: int, seed: int) -> np.ndarray:
    from scipy.ndimage import zoom

    g = np.random.default_rng(seed).random((h // cell + 2, w // cell + 2))
    return zoom(g, cell, order=3)[:h, :w]


def test_noise_texture_stability():
    n = _value_noise(96, 96, 6, 1)
    img = np.clip(np.dstack([n * 255, n * 200 + 20, 255 - n * 255]), 0, 255).astype(np.uint8)
    out = gpgpu_fx.mlaa(img)
    away = _away_from_edges(planes(img)["flags"])
    assert away.mean() > 0.3
    d = np.abs(out.astype(np.float64) - img)[..., :3].mean(axis=2)
    assert d[away].mean() <= 0.5
    # the change MLAA makes on this texture at all, for the record (it blurs noise)
    assert d.mean() < 4.0


def test_antialiased_text_stability():
    cv2 = pytest.importorskip("cv2")
    img = np.full((64, 200, 3), 235, np.uint8)
    cv2.putText(img, "MLAA aa text 0123", (4, 40), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (20, 20, 20), 1, cv2.LINE_AA)
    change = {}
    for mode in ("article", "fit"):
        for refine in (False, True):
            out = gpgpu_fx.mlaa(img, refine=refine, mode=mode)
            away = _away_from_edges(planes(img)["flags"])
            d = np.abs(out.astype(np.float64) - img).mean(axis=2)
            assert d[away].mean() <= 0.5
            change[mode, refine] = d.mean()
    # the stitching refinement alters the already smooth glyph edges less; mode "fit"
    # (which blends one direction per pixel and keeps corners) less than the article
    assert change["article", True] < 0.75 * change["article", False]
    assert change["fit", True] < change["fit", False]
    assert change["fit", True] < 0.5 * change["article", True]


@pytest.mark.parametrize("mode, ss", [("article", 2), ("fit", 3)])
def test_refinement_blurs_soft_steps_less(mode, ss):
    # an ss x ss-supersampled (partly antialiased) wedge: the refinement leaves more of
    # the existing soft steps alone than plain MLAA does, measured against 8x8 ground
    # truth (mode "fit": on 3x3 input; on 2x2 input its refinement costs PSNR, which the
    # benchmark's soft-input curve shows)
    ins = shapes2d.half_plane(14.0, 24.1, 24.3)
    soft = shapes2d.colorize(shapes2d.rasterize(ins, 48, 48, ss))
    truth = shapes2d.colorize(shapes2d.rasterize(ins, 48, 48, 8))
    plain = gpgpu_fx.mlaa(soft, refine=False, mode=mode)
    refined = gpgpu_fx.mlaa(soft, refine=True, mode=mode)
    ch_plain = np.abs(plain.astype(int) - soft).sum()
    ch_ref = np.abs(refined.astype(int) - soft).sum()
    assert ch_ref < ch_plain
    assert quality.psnr(refined, truth) > quality.psnr(plain, truth)


def test_subpixel_pan_stability():
    # under a 1/8-pixel pan MLAA pops less than no AA: smaller RMS change on edges and
    # a smaller departure from the ground truth's own change (the mean absolute change
    # itself is about the same for both, and for the ground truth: the bench reports it)
    r = pan_changes(shapes2d.composite_scene(64))
    assert r["mlaa"]["rms"] <= r["none"]["rms"]
    assert r["mlaa"]["error"] <= r["none"]["error"]
    assert r["mlaa"]["rms_error"] <= r["none"]["rms_error"]


def test_subpixel_features_are_reported_not_recovered():
    # MLAA cannot recover features thinner than a pixel: its edge-PSNR gain on 0.5 px
    # lines is far below the gain on wedges; the article's blends an isolated pixel away,
    # mode "fit" dims it (a dot is a bump on all four sides, blended one pass at a time)
    sc = {s.name: s for s in shapes2d.shapes(64)}

    def gain(name, mode):
        s = sc[name]
        return (quality.edge_psnr(gpgpu_fx.mlaa(s.aliased, mode=mode), s.truth, s.aliased)
                - quality.edge_psnr(s.aliased, s.truth, s.aliased))

    assert gain("wedge 10 deg", "article") > 4.0
    assert gain("line 0.5px 30 deg", "article") < 1.0
    assert gain("line 0.5px 30 deg", "fit") < 0.5 * gain("wedge 10 deg", "fit")
    dot = np.zeros((9, 9, 4), np.uint8)
    dot[..., 3] = 255
    dot[4, 4, :3] = 255
    out = gpgpu_fx.mlaa(dot, mode="article")
    assert out[4, 4, 0] <= 4  # four U's of area 1/4 each (in 1/255 steps): the dot is gone
    out = gpgpu_fx.mlaa(dot)
    assert 128 < out[4, 4, 0] < 255


# -- command line -------------------------------------------------------------------------

def test_cli_mlaa(tmp_path):
    from .conftest import run_cli

    from gpgpu_fx.io import read_image, write_image

    s = shapes2d.shapes(32, quick=True)[0]
    src = tmp_path / "in.png"
    write_image(src, s.aliased)
    r = run_cli("mlaa", str(src), "-o", str(tmp_path / "out.png"))
    assert r.returncode == 0, r.stderr
    assert np.array_equal(np.asarray(read_image(tmp_path / "out.png")), gpgpu_fx.mlaa(s.aliased))
    r = run_cli("mlaa", str(src), "-o", str(tmp_path / "e.png"), "--show-edges", "--threshold", "8")
    assert r.returncode == 0, r.stderr
    assert np.array_equal(np.asarray(read_image(tmp_path / "e.png")),
                          gpgpu_fx.mlaa(s.aliased, threshold=8, show_edges=True))
    r = run_cli("mlaa", str(src), "-o", str(tmp_path / "x.png"), "--edges", "depth")
    assert r.returncode != 0 and "Z" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x.png").exists()


def test_cli_depth_edges_from_exr(tmp_path):
    from .conftest import run_cli

    from gpgpu_fx.io import read_image, write_image

    s = shapes2d.shapes(32, quick=True)[2]
    rgb = s.aliased[..., :3].astype(np.float32) / 255.0
    z = np.where(s.aliased[..., 0] == s.aliased[0, 0, 0], 8.0, 2.0).astype(np.float32)
    src = tmp_path / "g.exr"
    write_image(src, np.dstack([rgb, z]), channels=["R", "G", "B", "Z"])
    r = run_cli("mlaa", str(src), "-o", str(tmp_path / "o.exr"), "--edges", "depth")
    assert r.returncode == 0, r.stderr
    out = read_image(tmp_path / "o.exr")
    assert out.meta.channels == ["R", "G", "B"]
    expect = gpgpu_fx.mlaa(np.ascontiguousarray(rgb), edges="depth", depth=z)
    assert np.abs(np.asarray(out, np.float32) - expect).max() <= 1e-3  # EXR half storage
    r = run_cli("mlaa", str(src), "-o", str(tmp_path / "p.exr"), "--edges", "depth", "--depth-channel", "Q")
    assert r.returncode == 1 and "R, G, B, Z" in r.stderr


def test_tiny_images_match_reference():
    rng = np.random.default_rng(8)
    for shape in ((1, 1, 4), (1, 9, 4), (9, 1, 4), (2, 2, 3), (3, 5), (5, 3, 2)):
        img = rng.integers(0, 256, shape, dtype=np.uint8)
        assert np.abs(gpgpu_fx.mlaa(img).astype(int) - ref.mlaa(img).astype(int)).max() <= 1


def test_registered_for_pipelines():
    from gpgpu_fx.registry import get

    spec = get("mlaa")
    assert spec.inputs == ("image",) and spec.optional_inputs == ("depth",)
    assert {"threshold", "edges", "show_edges", "max_search", "refine"} <= set(spec.params)


# -- mode "fit": what it adds over the article --------------------------------------------

def _gain(out, s):
    return quality.edge_psnr(out, s.truth, s.aliased) - quality.edge_psnr(s.aliased, s.truth, s.aliased)


def test_fit_leaves_already_exact_images_alone():
    # on-grid geometry (aliased == truth): rectangles, blocky text with 3 px strokes and
    # an 8 px checkerboard (X junctions of thick squares) come out unchanged; the
    # article's rounds every corner but the checkerboard's
    exact = [s for s in shapes2d.validation(96) if s.kind == "exact" and "1 px" not in s.name
             and "rectangles" not in s.name]
    rect = np.zeros((96, 96, 4), np.uint8)
    rect[..., 3] = 255
    rect[20:70, 15:80, :3] = (240, 200, 40)
    for img in [s.aliased for s in exact] + [rect]:
        assert np.array_equal(gpgpu_fx.mlaa(img), img)
    for img in [s.aliased for s in exact if "checker" not in s.name] + [rect]:
        assert not np.array_equal(gpgpu_fx.mlaa(img, mode="article"), img)


def _checker_cells(flags: np.ndarray) -> np.ndarray:
    """Pixels whose horizontal run is one pixel crossed on both rows at both ends, from the
    flags alone (the rule the weights pass follows, written out independently)."""
    h = (flags[:-1] & 1) > 0
    v = (flags & 2) > 0
    split = v[:-1] & v[1:]
    split[:, -1] = False  # no crossing edge past the last column
    left = np.zeros_like(split)
    left[:, 1:] = split[:, :-1]
    out = np.zeros(flags.shape, bool)
    out[:-1] = h & left & split
    return out


def test_fit_leaves_checker_cells_alone():
    # uniform noise: almost every run is a checker cell (one pixel crossed on both rows at
    # both ends), where no silhouette can be read; mode "fit" gives those pixels no weight
    # from either pass and leaves the noise almost as it is (the article's runs span
    # whole rows there and end at the border: it changes nothing)
    rng = np.random.default_rng(4)
    img = rng.integers(0, 256, (61, 83, 4), dtype=np.uint8)
    p = planes(img)
    hc = _checker_cells(p["flags"])
    vc = _checker_cells(ref.transpose_flags(p["flags"])).T
    assert hc.mean() > 0.9 and vc.mean() > 0.9
    assert p["wd"][hc].max() == 0 and p["wu"][1:][hc[:-1]].max() == 0
    assert p["wr"][vc].max() == 0 and p["wl"][:, 1:][vc[:, :-1]].max() == 0
    assert (gpgpu_fx.mlaa(img) != img).any(axis=2).mean() < 0.05


def test_fit_scan_matches_reference_on_mixed_content():
    # the weights pass tests eight positions at once (aligned words, masked ends of rows,
    # the word before a run carried over): a frame of odd size with uniform noise, grain
    # on a ramp, flat areas and shapes side by side gives the reference's weights
    rng = np.random.default_rng(9)
    h, w = 45, 91
    img = np.zeros((h, w, 4), np.uint8)
    img[..., 3] = 255
    img[:, :30, :3] = rng.integers(0, 256, (h, 30, 3))
    ramp = np.linspace(40, 220, 31)[None, :, None] + rng.normal(0, 6, (h, 31, 3))
    img[:, 30:61, :3] = np.clip(ramp, 0, 255)
    img[:, 61:, :3] = shapes2d.colorize(shapes2d.rasterize(shapes2d.disc(11.3, 15.2, 22.1), h, 30, 1))[..., :3]
    img[5:9, 40:52, :3] = 0  # a flat bar inside the grain
    for im in (img, np.ascontiguousarray(img[:, 3:])):  # two row alignments
        p = planes(im)
        wref = ref.fit_weights(ref.discontinuities(im), ref.luma(im), 16)
        for k in ("wd", "wu", "wr", "wl"):
            assert np.abs(p[k].astype(int) - wref[k]).max() <= 1, k
        assert np.abs(gpgpu_fx.mlaa(im).astype(int) - ref.mlaa(im).astype(int)).max() <= 1


def test_fit_45_degree_staircase_takes_one_eighth():
    # a 45 degree staircase: both passes see the same steps; blended once, each pixel
    # beside a step takes the 1/8 its corner triangle covers (the article's takes 1/4)
    top = [3 + x for x in range(20)]
    img = profile_image(top, h=26)
    d = gpgpu_fx.mlaa(img)[..., 0].astype(int) - img[..., 0]
    inner = d[5:20, 2:18]
    assert set(np.unique(inner)) == {-32, 0, 32}
    assert (gpgpu_fx.mlaa(img, mode="article")[5:20, 2:18, 0].astype(int) - img[5:20, 2:18, 0]).max() == 64


def test_fit_two_pixel_risers_are_stairs_not_corners():
    # an edge at 45 degrees drawn in 2 px steps (as curves and edges near 45 degrees alias):
    # at each step the crossing edge goes on one pixel and a stair follows there, so the
    # steps are a staircase and blended (the corner rule kept all of them sharp before);
    # 2 px strokes on the grid, where nothing follows, keep their corners (validation's
    # "strokes on the grid, 2 px", asserted unchanged above)
    top = [4 + 2 * (x // 2) for x in range(20)]
    img = profile_image(top, h=30)
    d = gpgpu_fx.mlaa(img)[..., 0].astype(int) - img[..., 0]
    diag = np.array([d[4 + i, 1 + i] for i in range(16)])
    assert (diag != 0).all()
    assert (diag[::2] < 0).all() and (diag[1::2] > 0).all()  # light side darkens, dark side lightens
    assert d.sum() == 0 and (d != 0).sum() == 18


@pytest.mark.parametrize("angle", [3.0, 7.0, 45.0, 80.0])
def test_fit_follows_thin_lines(angle):
    # a 1 px line: its two edges are adjacent and its stairs meet at X junctions; the
    # article's merges them and the line fades (gain below 0 dB), mode "fit" follows the
    # one-pixel-thick diagonal and gains; the 45 degree line keeps its core
    c = 48.137
    s = shapes2d.render("l", shapes2d.line(1.0, angle, c, c, 76.8), 96)
    assert _gain(gpgpu_fx.mlaa(s.aliased, mode="article"), s) < 1.0
    assert _gain(gpgpu_fx.mlaa(s.aliased), s) > 3.0
    if angle == 45.0:
        on = s.aliased[..., 0] == 240
        assert gpgpu_fx.mlaa(s.aliased)[on, 0].min() > 160


def test_fit_validation_set():
    # the held-out shapes (other angles, colours, clipped shapes, glyphs, crossings):
    # no case gets worse than no antialiasing, and the pooled gain is far above the
    # article's
    pooled = {}
    for mode in ("article", "fit"):
        e_none = e_out = 0.0
        for s in shapes2d.validation(96):
            m = quality.edge_mask(s.truth, s.aliased)
            if not m.any():
                continue
            out = gpgpu_fx.mlaa(s.aliased, mode=mode)
            if mode == "fit":
                assert _gain(out, s) > -0.05, s.name
            e_out += quality.mse(out, s.truth, m) * m.sum()
            e_none += quality.mse(s.aliased, s.truth, m) * m.sum()
        pooled[mode] = 10 * np.log10(e_none / e_out)
    assert pooled["fit"] > pooled["article"] + 3.0


def test_fit_bars_on_the_shared_smaa_cases(shared_data):
    # issue #13's bars on the 33 cases beside SMAA 1x outputs (figures in the benchmark)
    import json

    from gpgpu_fx.io import read_image

    d = shared_data / "mlaa"
    if not (d / "smaa.json").is_file():
        pytest.skip("shared MLAA data not present")
    j = json.loads((d / "smaa.json").read_text())
    e_none = e_out = 0.0
    gains = []
    for c in j["cases"]:
        al = np.asarray(read_image(d / f"{c['file']}.aliased.png"))
        gt = np.asarray(read_image(d / f"{c['file']}.truth.png"))
        out = gpgpu_fx.mlaa(al)
        if c["edge_pixels"] == 0:
            assert quality.rmse(out[..., :3], gt[..., :3]) <= c["smaa_high_rmse_lsb_vs_truth"]
            continue
        m = quality.edge_mask(gt, al)
        gains.append(quality.edge_psnr(out, gt, al) - c["no_aa_edge_psnr"])
        e_out += quality.mse(out, gt, m) * m.sum()
        e_none += c["no_aa_sq_err"]
    s = j["summary"]["smaa_high"]
    assert 10 * np.log10(e_none / e_out) >= s["pooled_gain_db"]
    assert np.mean(gains) >= s["mean_gain_db"]
    assert min(gains) > 0.0


# -- pixel types and colour ---------------------------------------------------------------

def test_pixel_types_behave_alike():
    # uint8, uint16, float16 and float32 (numpy and device) find the same shapes and
    # blend by the same weights: results agree to the types' rounding
    for s in shapes2d.shapes(48, quick=True) + shapes2d.validation(48)[:6]:
        u8 = s.aliased
        f = u8.astype(np.float32) / 255.0
        o8 = gpgpu_fx.mlaa(u8).astype(np.float64)
        outs = {"float32": gpgpu_fx.mlaa(f).astype(np.float64) * 255,
                "float16": gpgpu_fx.mlaa(f.astype(np.float16)).astype(np.float64) * 255,
                "uint16": gpgpu_fx.mlaa(u8.astype(np.uint16) * 257).astype(np.float64) / 257}
        for k, o in outs.items():
            assert np.abs(o - o8).max() <= 1.0, k
        f16 = f.astype(np.float16)  # (kept alive: a zero-copy DeviceImage reads it in place)
        hd = gpgpu_fx.mlaa(DeviceImage.from_numpy(f16))
        assert isinstance(hd, DeviceImage) and hd.dtype == np.float16
        assert np.array_equal(hd.to_numpy(), gpgpu_fx.mlaa(f16))
        r = ref.mlaa(f16)
        assert np.abs(hd.to_numpy().astype(np.float32) - r.astype(np.float32)).max() <= 1.0 / 255 + 1e-3


def _linear_edges():
    # scene-linear: a 20 degree edge from 0.01 to 0.05 (26 -> 63 on an sRGB display) on
    # the left, one from 5.0 to 5.1 (both white on the display) on the right
    yy, xx = np.mgrid[:32, :32]
    low = np.where(yy > 8 + 0.36 * xx, 0.05, 0.01)
    high = np.where(yy > 8 + 0.36 * xx, 5.1, 5.0)
    img = np.concatenate([low, np.full((32, 4), 0.01), high], axis=1)
    return np.ascontiguousarray(np.repeat(img[..., None], 3, axis=2).astype(np.float32))


def test_threshold_on_display_referred_values():
    from gpgpu_fx.io import Image, ImageMeta

    img = _linear_edges()
    left, right = np.s_[:, :32], np.s_[:, 36:]
    plain = gpgpu_fx.mlaa(img)  # untagged: values as displayed, 1.0 = 255
    assert np.array_equal(plain[left], img[left]) and not np.array_equal(plain[right], img[right])
    tagged = Image(img, ImageMeta(channels=["R", "G", "B"], attributes={"oiio:ColorSpace": ("string", "lin_rec709")}))
    for out in (gpgpu_fx.mlaa(img, colorspace="lin_rec709"), gpgpu_fx.mlaa(tagged)):
        assert not np.array_equal(out[left], img[left])  # 0.01 -> 0.05 found and blended
        assert np.array_equal(out[right], img[right])     # 5.0 -> 5.1: one white on screen
        # blended in linear: mixes of the two linear values, never outside them
        assert out[left].min() >= 0.01 - 1e-6 and out[left].max() <= 0.05 + 1e-6
        assert np.abs(out - ref.mlaa(img, colorspace="lin_rec709")).max() <= 0.1 / 255
    i16 = img.astype(np.float16)
    h = gpgpu_fx.mlaa(DeviceImage.from_numpy(i16), colorspace="lin_rec709").to_numpy()
    assert not np.array_equal(h[left], img[left].astype(np.float16))
    assert np.array_equal(h[right], img[right].astype(np.float16))
    with pytest.raises(UsageError, match="colour space"):
        gpgpu_fx.mlaa(img, colorspace="no such space")


def test_cli_colorspace_on_linear_exr(tmp_path):
    from .conftest import run_cli

    from gpgpu_fx.io import read_image, write_image

    img = _linear_edges()
    src = tmp_path / "lin.exr"
    write_image(src, img)
    r = run_cli("mlaa", str(src), "-o", str(tmp_path / "o.exr"), "--colorspace", "lin_rec709")
    assert r.returncode == 0, r.stderr
    out = np.asarray(read_image(tmp_path / "o.exr"), np.float32)
    assert np.abs(out - gpgpu_fx.mlaa(img, colorspace="lin_rec709")).max() <= 1e-2 * 0.05
    r = run_cli("mlaa", str(src), "-o", str(tmp_path / "x.exr"), "--colorspace", "nope")
    assert r.returncode != 0 and "colour space" in r.stderr and "Traceback" not in r.stderr
