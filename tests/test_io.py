"""OpenImageIO reading and writing: channels, parts, windows, metadata, damaged files."""

from __future__ import annotations

import numpy as np
import pytest

import gpgpu_fx
from gpgpu_fx.errors import ChannelError, ImageIOError
from gpgpu_fx.io import image_info, read_parts, write_parts


@pytest.mark.parametrize("ext,dtype", [(".png", np.uint8), (".png", np.uint16), (".tif", np.uint8),
                                       (".tif", np.uint16), (".tif", np.float32), (".exr", np.float16),
                                       (".exr", np.float32)])
def test_roundtrip_lossless(tmp_path, ext, dtype):
    rng = np.random.default_rng(0)
    if np.dtype(dtype).kind == "u":
        img = rng.integers(0, np.iinfo(dtype).max + 1, (23, 31, 4), dtype=dtype)
    else:
        img = (rng.standard_normal((23, 31, 4)) * 10).astype(dtype)  # negative and > 1 kept
    gpgpu_fx.write_image(tmp_path / f"a{ext}", img)
    back = gpgpu_fx.read_image(tmp_path / f"a{ext}")
    assert back.dtype == dtype and back.meta.channels == ["R", "G", "B", "A"]
    assert np.array_equal(back, img)


def test_jpeg_is_close(tmp_path):
    img = np.full((16, 16, 3), 120, np.uint8)
    gpgpu_fx.write_image(tmp_path / "a.jpg", img)
    back = gpgpu_fx.read_image(tmp_path / "a.jpg")
    assert back.shape == img.shape and np.abs(back.astype(int) - 120).max() <= 2


def test_single_channel_is_2d_and_selection_order(tmp_path):
    img = np.arange(2 * 3 * 3, dtype=np.float32).reshape(2, 3, 3)
    gpgpu_fx.write_image(tmp_path / "a.exr", img)
    g = gpgpu_fx.read_image(tmp_path / "a.exr", "G")
    assert g.shape == (2, 3) and np.array_equal(g, img[..., 1])
    bgr = gpgpu_fx.read_image(tmp_path / "a.exr", "B,G,R")
    assert np.array_equal(bgr, img[..., ::-1]) and bgr.meta.channels == ["B", "G", "R"]


def test_display_window_roundtrip(exr_images, tmp_path):
    for name in ["t01.exr", "t02.exr", "t03.exr"]:
        src = exr_images / "DisplayWindow" / name
        img = gpgpu_fx.read_image(src)
        gpgpu_fx.write_image(tmp_path / name, img)
        a, b = image_info(src).parts[0], image_info(tmp_path / name).parts[0]
        assert (a.data_window, a.display_window) == (b.data_window, b.display_window)
        assert np.array_equal(gpgpu_fx.read_image(tmp_path / name), img)
    # t03's display window is offset and smaller than its data window
    assert image_info(exr_images / "DisplayWindow/t03.exr").parts[0].display_window == (30, 20, 370, 280)


def test_beachball_parts_views_and_data_window(exr_images, tmp_path):
    path = exr_images / "Beachball/multipart.0001.exr"
    info = image_info(path)
    assert len(info.parts) == 10
    names = [p.name for p in info.parts]
    assert "depth_left" in names and "rgba_right" in names
    z = gpgpu_fx.read_image(path, "Z", part="depth_left")
    assert z.ndim == 2 and z.meta.part == "depth_left"
    assert z.meta.data_window == (688, 245, 877, 876)
    assert z.meta.display_window == (0, 0, 2048, 1556)
    assert z.meta.attributes["view"][1] == "left"
    z_idx = gpgpu_fx.read_image(path, part=names.index("depth_right"))
    assert z_idx.meta.part == "depth_right"
    rgba = gpgpu_fx.read_image(path, "R,G,B,A", part="rgba_left")
    gpgpu_fx.write_image(tmp_path / "o.exr", rgba)
    back = image_info(tmp_path / "o.exr").parts[0]
    assert back.data_window == (688, 245, 877, 876) and back.display_window == (0, 0, 2048, 1556)


def test_layer_prefix_in_single_part(exr_images):
    img = gpgpu_fx.read_image(exr_images / "Beachball/singlepart.0001.exr", "left")
    assert img.meta.channels == ["left.R", "left.G", "left.B", "left.A", "left.Z"]


def test_blender_layers(blender_gbuffer, tmp_path):
    n = gpgpu_fx.read_image(blender_gbuffer, "ViewLayer.Normal")
    assert n.shape == (360, 640, 3) and n.dtype == np.float32
    assert n.meta.channels == ["ViewLayer.Normal.X", "ViewLayer.Normal.Y", "ViewLayer.Normal.Z"]
    lengths = np.linalg.norm(n.reshape(-1, 3), axis=1)
    assert np.median(lengths) == pytest.approx(1.0, abs=1e-3)  # unit normals, read correctly
    z = gpgpu_fx.read_image(blender_gbuffer, "Z", part="ViewLayer.Depth")
    assert z.shape == (360, 640)
    parts = read_parts(blender_gbuffer)
    write_parts(tmp_path / "copy.exr", parts)
    a, b = image_info(blender_gbuffer), image_info(tmp_path / "copy.exr")
    assert [p.name for p in a.parts] == [p.name for p in b.parts]
    assert a.all_channels() == b.all_channels()
    for p in parts:
        assert np.array_equal(gpgpu_fx.read_image(tmp_path / "copy.exr", part=p.meta.part), p,
                              equal_nan=True)


def test_metadata_carried(tmp_path):
    from gpgpu_fx.io import Image, ImageMeta

    meta = ImageMeta(channels=["R", "G", "B"], attributes={"studio:shot": ("string", "sh010"), "Copyright": ("string", "vfx dept")})
    img = Image(np.zeros((4, 5, 3), np.float32), meta)
    gpgpu_fx.write_image(tmp_path / "m.exr", img)
    back = gpgpu_fx.read_image(tmp_path / "m.exr")
    assert back.meta.attributes["studio:shot"][1] == "sh010"
    assert back.meta.attributes["Copyright"][1] == "vfx dept"


def test_unknown_channel_lists_channels(blender_gbuffer):
    with pytest.raises(ChannelError) as e:
        gpgpu_fx.read_image(blender_gbuffer, "P.X")
    msg = str(e.value)
    assert "ViewLayer.Position.X" in msg and "ViewLayer.Depth.Z" in msg and "\n" not in msg


def test_unknown_part(exr_images):
    with pytest.raises(ChannelError, match="rgba_left"):
        gpgpu_fx.read_image(exr_images / "Beachball/multipart.0001.exr", part="nope")


def test_missing_file(tmp_path):
    with pytest.raises(ImageIOError, match="no such file"):
        gpgpu_fx.read_image(tmp_path / "missing.exr")


def test_damaged_files_raise_clear_errors(exr_images):
    files = sorted(p for p in (exr_images / "Damaged").iterdir() if p.suffix != ".rst")
    assert len(files) >= 10
    for f in files:
        with pytest.raises(ImageIOError) as e:
            gpgpu_fx.read_image(f)
        assert str(f.name) in str(e.value) and "\n" not in str(e.value)


def test_no_partial_output_on_failure(tmp_path):
    target = tmp_path / "out.exr"
    with pytest.raises(Exception):
        gpgpu_fx.write_image(target, np.zeros((4, 4, 3), np.float32), channels=["R", "G"])
    assert list(tmp_path.iterdir()) == []


def test_write_replaces_atomically(tmp_path):
    target = tmp_path / "out.png"
    gpgpu_fx.write_image(target, np.zeros((4, 4), np.uint8))
    gpgpu_fx.write_image(target, np.full((4, 4), 7, np.uint8))
    assert [p.name for p in tmp_path.iterdir()] == ["out.png"]
    assert (gpgpu_fx.read_image(target) == 7).all()


def test_float_to_png_scales_and_warns(tmp_path):
    img = np.array([[0.0, 0.5, 2.0]], np.float32)
    with pytest.warns(UserWarning, match="clipped"):
        gpgpu_fx.write_image(tmp_path / "f.png", img)
    assert gpgpu_fx.read_image(tmp_path / "f.png").tolist() == [[0, 128, 255]]


def test_output_has_default_permissions(tmp_path):
    import os

    gpgpu_fx.write_image(tmp_path / "p.png", np.zeros((2, 2), np.uint8))
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "p.png").stat().st_mode & 0o777 == 0o666 & ~umask


def test_written_file_that_does_not_read_back_is_one_clear_error(tmp_path, monkeypatch):
    """The read-back check: a written file OpenImageIO cannot open again is an ImageIOError
    naming the output (not an exception from formatting OpenImageIO's error), the old file
    stays and no temporary is left."""
    import gpgpu_fx.io as gio

    out = tmp_path / "o.exr"
    gpgpu_fx.write_image(out, np.zeros((4, 5, 3), np.float32))
    before = out.read_bytes()

    real_open = gio.oiio.ImageInput.open

    class Unreadable:  # fails as OpenImageIO does, leaving its error message to read
        @staticmethod
        def open(*a, **k):
            return real_open(str(tmp_path / "no-such-file.exr"))

    monkeypatch.setattr(gio.oiio, "ImageInput", Unreadable)
    with pytest.raises(ImageIOError, match=r"o\.exr: the written file does not read back"):
        gpgpu_fx.write_image(out, np.ones((4, 5, 3), np.float32))
    monkeypatch.undo()
    assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.exr"]
