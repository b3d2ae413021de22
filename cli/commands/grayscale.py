"""`gpgpu-fx grayscale IN -o OUT`: luminance of an RGB(A) image."""

from __future__ import annotations

import argparse

from ..common import add_output, add_view_args, command_parser, read_views, write_views

EPILOG = """examples:
  gpgpu-fx grayscale photo.png -o gray.png
  gpgpu-fx grayscale render.exr -o gray.exr --method rec709
  gpgpu-fx grayscale photo.png -o gray.png --keep-channels   # RGBA out, alpha kept
  gpgpu-fx grayscale stereo.exr -o gray.exr                  # every view, each its own part
  gpgpu-fx grayscale shot.exr -o gray.exr -d float --compression zip

The output keeps the input's pixel type (half stays half; -d changes it), data and
display windows, metadata and colour space tag (oiio:ColorSpace): an sRGB PNG written as
EXR is tagged srgb_rec709_scene, as oiiotool does, not passed off as linear.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = command_parser(
        sub, "grayscale", help="convert an RGB(A) image to luminance",
        description="Convert an RGB or RGBA image to luminance on the OpenCL device. "
        "8- and 16-bit data keep their scale; float (EXR) data is converted on its natural "
        "scale and never clipped.",
        epilog=EPILOG)
    p.add_argument("input", metavar="IN", help="input image (PNG, JPEG, TIFF, EXR, ...)")
    add_output(p)
    p.add_argument("--method", choices=["auto", "seed", "rec709", "rec601"], default="auto",
                   help="auto (default): rec709 on scene-linear data (EXR, or a linear "
                   "oiio:ColorSpace tag), seed on display-referred data (PNG, JPEG, sRGB tag); "
                   "seed: sqrt(0.241 R^2 + 0.691 G^2 + 0.068 B^2) (the article's, for sRGB code "
                   "values); rec709 / rec601: BT.709 / BT.601 weights (rec709 on linear data is "
                   "luminance)")
    p.add_argument("--keep-channels", action="store_true",
                   help="write gray into R, G and B and keep alpha, instead of one channel")
    p.add_argument("--channels", metavar="R,G,B",
                   help="input channels to use (names or a layer prefix); default: the first "
                   "part's R, G, B (and A)")
    add_view_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from gpgpu_fx.effects.grayscale import grayscale

    views = read_views(args.input, args.channels, "grayscale", args.part, args.view)
    write_views(args, views, [grayscale(v.image, args.method, keep_channels=args.keep_channels)
                              for v in views])
    return 0
