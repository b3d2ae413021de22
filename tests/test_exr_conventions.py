"""EXR in, EXR out the way VFX tools expect: data and display windows, metadata, half
float in and out, colour space tags, stereo views, -d / --compression, and the library
round trip ``write_image(p, effect(read_image(q)))``.

Sources: the OpenEXR test images (DisplayWindow/t03, ScanLines/Desk, the Beachball
stereo multi-part frame) when ``../shared/data`` is present, and a synthetic file laid
out as OpenEXR's DisplayWindow/t08 (data window (30, 40) 400x300 inside a 501x401
display window), which every test run has.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gpgpu_fx
from gpgpu_fx.io import Image, ImageMeta, image_info, read_image, write_image
from tests.conftest import ROOT, run_cli

PIPES = ROOT / "samples" / "pipelines"


@pytest.fixture(scope="module")
def t08(tmp_path_factory) -> Path:
    """Half RGB with data window (30, 40) 400x300 in display window (0, 0) 501x401, a
    studio attribute and a scene-linear colour space tag."""
    p = tmp_path_factory.mktemp("t08") / "t08.exr"
    yy, xx = np.mgrid[0:300, 0:400]
    rgb = np.stack([(xx // 20 % 2) * 0.8 + 0.1, (yy // 20 % 2) * 0.6 + 0.2, xx / 400.0], -1)
    meta = ImageMeta(["R", "G", "B"], data_window=(30, 40, 400, 300), display_window=(0, 0, 501, 401),
                     attributes={"studio:shot": ("string", "sh010"),
                                 "oiio:ColorSpace": ("string", "lin_rec709_scene")})
    write_image(p, Image(rgb.astype(np.float16), meta))
    return p


def _part(path, index=0):
    return image_info(path).parts[index]


def _same_windows(out_part, src_part):
    assert out_part.data_window == src_part.data_window, (out_part, src_part)
    assert out_part.display_window == src_part.display_window, (out_part, src_part)


def _ok(r):
    assert r.returncode == 0, r.stderr
    return r


# -- commands and sample pipelines: windows, half in / half out --------------------------

@pytest.mark.parametrize("cmd", [["grayscale"], ["mlaa"], ["run", str(PIPES / "grayscale_mlaa.toml")]])
def test_t08_layout_kept_by_commands(t08, tmp_path, cmd):
    out = tmp_path / "o.exr"
    _ok(run_cli(*cmd, str(t08), "-o", str(out)))
    o, s = _part(out), _part(t08)
    _same_windows(o, s)
    assert set(o.formats) == {"half"}
    back = read_image(out)
    assert back.meta.attributes["studio:shot"][1] == "sh010"
    assert back.meta.colorspace == "lin_rec709_scene"


@pytest.mark.parametrize("name,cmd", [
    ("ScanLines/Desk.exr", ["grayscale"]), ("ScanLines/Desk.exr", ["mlaa"]),
    ("ScanLines/Desk.exr", ["run", str(PIPES / "grayscale_mlaa.toml")]),
    ("DisplayWindow/t03.exr", ["run", str(PIPES / "grayscale_mlaa.toml")]),  # a smaller, offset display window
])
def test_openexr_images_kept(exr_images, tmp_path, name, cmd):
    src = exr_images / name
    out = tmp_path / "o.exr"
    _ok(run_cli(*cmd, str(src), "-o", str(out)))
    o, s = _part(out), _part(src)
    _same_windows(o, s)
    assert set(o.formats) == {"half"} and o.compression == s.compression


@pytest.fixture(scope="module")
def beachball(exr_images) -> Path:
    p = exr_images / "Beachball" / "multipart.0001.exr"
    if not p.is_file():
        pytest.skip("Beachball frame not present")
    return p


def test_beachball_mlaa_keeps_both_views(beachball, tmp_path):
    """Every view is processed; each output part keeps its source part's name, view and
    windows (the views' windows differ by 34 pixels)."""
    out = tmp_path / "aa.exr"
    _ok(run_cli("mlaa", str(beachball), "-o", str(out)))
    src = {p.name: p for p in image_info(beachball).parts}
    parts = image_info(out).parts
    assert sorted(p.name for p in parts) == ["rgba_left", "rgba_right"]
    for p in parts:
        _same_windows(p, src[p.name])
        assert p.view == src[p.name].view and set(p.formats) == {"half"}
    left = _ok(run_cli("mlaa", str(beachball), "-o", str(tmp_path / "l.exr"), "--view", "left"))
    assert left.returncode == 0
    (lp,) = image_info(tmp_path / "l.exr").parts
    _same_windows(lp, src["rgba_left"])
    assert lp.view == "left"


def test_beachball_ssao_part_and_windows(beachball, tmp_path):
    """AO per view from that view's depth part, with the depth part's windows (not part
    0's); --add-channel's new part likewise."""
    src = {p.name: p for p in image_info(beachball).parts}
    out = tmp_path / "ao.exr"
    _ok(run_cli("ssao", str(beachball), "-o", str(out), "--fov", "40", "--view", "left", "--samples", "8"))
    (p,) = image_info(out).parts
    _same_windows(p, src["depth_left"])
    assert p.view == "left" and p.formats == ["half"]
    add = tmp_path / "add.exr"
    _ok(run_cli("ssao", str(beachball), "-o", str(add), "--fov", "40", "--view", "left", "--samples", "8",
                "--add-channel"))
    parts = image_info(add).parts
    assert [q.name for q in parts[:-1]] == [q.name for q in image_info(beachball).parts]
    _same_windows(parts[-1], src["depth_left"])
    assert parts[-1].view == "left"


def test_beachball_sample_pipeline_half(beachball, tmp_path):
    out = tmp_path / "bb.exr"
    _ok(run_cli("run", str(PIPES / "beachball_depth_ssao.toml"), str(beachball), "-o", str(out)))
    (p,) = image_info(out).parts
    _same_windows(p, image_info(beachball).parts[4])  # rgba_left
    assert p.channels == ["R", "G", "B", "A", "AO"] and set(p.formats) == {"half"}
    _ok(run_cli("run", str(PIPES / "beachball_depth_ssao.toml"), str(beachball), "-o", str(out),
                "-d", "float", "--compression", "dwaa"))
    (p,) = image_info(out).parts
    assert set(p.formats) == {"float"} and p.compression == "dwaa"


def test_blender_float_stays_float(blender_gbuffer, tmp_path):
    out = tmp_path / "ao.exr"
    _ok(run_cli("ssao", str(blender_gbuffer), "-o", str(out), "--samples", "8"))
    (p,) = image_info(out).parts
    assert p.formats == ["float"] and p.display_window == (0, 0, 640, 360)


# -- the library path ----------------------------------------------------------------------

@pytest.mark.parametrize("effect", ["grayscale", "mlaa", "composite_ao", "normals_from_position",
                                    "position_from_depth", "ssao"])
@pytest.mark.parametrize("kind", ["numpy", "device"])
def test_library_round_trip_keeps_windows_and_metadata(t08, tmp_path, effect, kind):
    """``write_image(p, effect(read_image(q)))`` for every image effect, numpy and
    DeviceImage: the output file has the source's windows, attributes and half type."""
    from gpgpu_fx.image import DeviceImage

    img = read_image(t08)
    z = Image((np.asarray(img, np.float32)[..., 2] + 1).astype(np.float16), img.meta.with_channels(["Z"]))
    ao = np.full(img.shape[:2], 0.25, np.float32)
    up = (lambda a: DeviceImage.from_numpy(a)) if kind == "device" else (lambda a: a)
    calls = {
        "grayscale": lambda: gpgpu_fx.grayscale(up(img)),
        "mlaa": lambda: gpgpu_fx.mlaa(up(img)),
        "composite_ao": lambda: gpgpu_fx.composite_ao(up(img), ao),
        "position_from_depth": lambda: gpgpu_fx.position_from_depth(up(z), fov_y=40),
        "normals_from_position": lambda: gpgpu_fx.normals_from_position(
            up(Image(np.asarray(gpgpu_fx.position_from_depth(z, fov_y=40)), img.meta))),
        "ssao": lambda: gpgpu_fx.ssao(up(Image(np.asarray(gpgpu_fx.position_from_depth(z, fov_y=40)), img.meta)),
                                      gpgpu_fx.normals_from_position(gpgpu_fx.position_from_depth(z, fov_y=40)),
                                      samples=8, fov_y=40),
    }
    res = calls[effect]()
    assert isinstance(res, DeviceImage) == (kind == "device")
    out = tmp_path / "o.exr"
    write_image(out, res)
    o, s = _part(out), _part(t08)
    _same_windows(o, s)
    assert set(o.formats) == {"half"}  # half in, half out
    back = read_image(out)
    assert back.meta.attributes["studio:shot"][1] == "sh010"


def test_effect_results_carry_meta(t08):
    img = read_image(t08)
    g = gpgpu_fx.grayscale(img)
    assert g.meta.channels == ["Y"] and g.meta.data_window == (30, 40, 400, 300)
    k = gpgpu_fx.grayscale(img, keep_channels=True)
    assert k.meta.channels == ["R", "G", "B"]
    plain = gpgpu_fx.grayscale(np.asarray(img))
    assert not hasattr(plain, "meta")  # no invented metadata


def test_half_device_images_in_every_float_effect(t08):
    """A half DeviceImage goes in and comes out half, with the float32 result rounded."""
    from gpgpu_fx.image import DeviceImage

    img = np.asarray(read_image(t08))
    d = DeviceImage.from_numpy(img)
    for fn in (gpgpu_fx.mlaa, gpgpu_fx.grayscale, lambda a: gpgpu_fx.composite_ao(a, np.zeros(img.shape[:2], np.float32))):
        out = fn(d)
        want = fn(img.astype(np.float32))
        assert out.dtype == np.float16
        np.testing.assert_array_equal(np.asarray(out), np.asarray(want).astype(np.float16))


# -- colour, views, pixel types -----------------------------------------------------------

def test_png_to_exr_is_tagged_srgb(tmp_path):
    """sRGB code values in an EXR are tagged as such (as oiiotool does), never untagged."""
    out = tmp_path / "h.exr"
    _ok(run_cli("grayscale", str(ROOT / "samples" / "house.png"), "-o", str(out)))
    assert read_image(out).meta.colorspace == "srgb_rec709_scene"


def test_grayscale_auto_picks_by_colour_space(t08):
    from gpgpu_fx.reference.grayscale import grayscale as ref

    lin = read_image(t08)  # tagged lin_rec709_scene: luminance
    np.testing.assert_allclose(np.asarray(gpgpu_fx.grayscale(lin, "auto"), np.float32),
                               ref(np.asarray(lin, np.float32), "rec709"), atol=2e-3)
    srgb = Image(np.asarray(lin), lin.meta.with_channels(["R", "G", "B"]))
    srgb.meta.attributes["oiio:ColorSpace"] = ("string", "srgb_rec709_scene")
    np.testing.assert_allclose(np.asarray(gpgpu_fx.grayscale(srgb, "auto"), np.float32),
                               ref(np.asarray(lin, np.float32), "seed"), atol=2e-3)


def test_multiview_not_claimed_when_not_held(exr_images, tmp_path):
    src = exr_images / "Beachball" / "singlepart.0001.exr"
    if not src.is_file():
        pytest.skip("Beachball single-part frame not present")
    both = tmp_path / "both.exr"
    _ok(run_cli("grayscale", str(src), "-o", str(both)))
    m = read_image(both).meta
    assert m.channels == ["Y", "left.Y"] and tuple(m.attributes["multiView"][1]) == ("right", "left")
    one = tmp_path / "one.exr"
    _ok(run_cli("grayscale", str(src), "-o", str(one), "--view", "right"))
    m = read_image(one).meta
    assert m.channels == ["Y"] and "multiView" not in m.attributes and m.view == "right"
    _same_windows(_part(one), _part(src))


def test_data_format_and_compression_flags(t08, tmp_path):
    out = tmp_path / "f.exr"
    _ok(run_cli("grayscale", str(t08), "-o", str(out), "-d", "float", "--compression", "zip"))
    p = _part(out)
    assert p.formats == ["float"] and p.compression == "zip"
    from gpgpu_fx.errors import UsageError

    with pytest.raises(UsageError, match="png"):
        write_image(tmp_path / "x.png", read_image(t08), dtype="half")
    with pytest.raises(UsageError, match="compression"):
        write_image(out, read_image(t08), compression="lzma")


def test_int_arrays_keep_their_values(tmp_path):
    for dt in (np.int32, np.int64):
        a = np.arange(256, dtype=dt).reshape(16, 16)
        write_image(tmp_path / "i.png", a)
        np.testing.assert_array_equal(read_image(tmp_path / "i.png"), a.astype(np.uint8))
    from gpgpu_fx.errors import UsageError

    with pytest.raises(UsageError, match="0..255"):
        write_image(tmp_path / "i.jpg", np.arange(300, dtype=np.int32).reshape(15, 20))


# -- interop ---------------------------------------------------------------------------------

def test_device_image_interop(t08):
    import pyopencl.array as cla

    from gpgpu_fx.image import DeviceImage
    from gpgpu_fx.runtime import get_device

    img = np.asarray(read_image(t08), np.float32)
    d = DeviceImage.from_numpy(img)
    a = np.asarray(d)
    assert a.shape == img.shape and np.array_equal(a, img)
    q = get_device().queue
    ca = cla.to_device(q, img)
    out = gpgpu_fx.mlaa(ca)
    assert isinstance(out, cla.Array) and np.array_equal(out.get(), gpgpu_fx.mlaa(img))
    f64 = gpgpu_fx.grayscale(img.astype(np.float64), "rec709")  # computed in float32
    assert f64.dtype == np.float32
    np.testing.assert_array_equal(f64, gpgpu_fx.grayscale(img, "rec709"))
    from gpgpu_fx.errors import UsageError

    for fn in (gpgpu_fx.grayscale, gpgpu_fx.mlaa, gpgpu_fx.normals_from_position, gpgpu_fx.position_from_depth):
        with pytest.raises(UsageError, match="empty"):
            fn(np.zeros((0, 5, 3), np.float32))


def test_numpy_input_beside_a_device_image_outlives_the_call():
    """A DeviceImage call returns before its kernels run: a temporary numpy input given
    beside it is copied, not wrapped, so freeing it cannot change the result."""
    from gpgpu_fx.image import DeviceImage

    img = np.random.default_rng(0).random((120, 160, 3)).astype(np.float16)
    d = DeviceImage.from_numpy(img)
    want = gpgpu_fx.composite_ao(img.astype(np.float32), np.zeros((120, 160), np.float32)).astype(np.float16)
    outs = []
    for _ in range(12):
        outs.append(gpgpu_fx.composite_ao(d, np.zeros((120, 160), np.float32)))
        junk = [np.full((120, 160), 1e4, np.float32) for _ in range(3)]  # reuses the freed memory
        del junk
    for o in outs:
        np.testing.assert_array_equal(np.asarray(o), want)
