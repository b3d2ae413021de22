"""`gpgpu-fx cellular -o OUT`: cellular (Worley) texture images."""

from __future__ import annotations

import argparse

from ..common import parse_size, require_float_file, texture_parser, write_kwargs

EPILOG = """examples:
  gpgpu-fx cellular -o cells.png --size 512x512 --cells 8
  gpgpu-fx cellular -o cracks.png --cells 16 --feature f2-f1 --metric manhattan --seed 1
  gpgpu-fx cellular -o raw.exr --cells 12x6 --raw          # distances in cell units
  gpgpu-fx cellular -o fast.png --cells 8 --search 3x3 --jitter 0.6

Values are normalised to 0..1 with the min/max reduction (8-bit files get 0-255, EXR
float). The texture tiles seamlessly unless --no-tile. --search 3x3 is the article's
light-speed search: exact only for jitter <= 2/3 (euclidean), 1/2 (manhattan); the default
'exact' adds only the ring cells that can hold a closer point.
"""


def _cells(text: str) -> tuple[int, int]:
    try:
        w, h = parse_size(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"cells must look like 8 or 8x4, not {text!r}") from None
    return w, h


def register(sub: argparse._SubParsersAction) -> None:
    p = texture_parser(
        sub, "cellular", help="cellular (Worley) textures: F1, F2, F2-F1, cell value..., exact or 3x3 search",
        description="Write a cellular texture: one hashed, jittered feature point per grid "
        "cell (nothing stored, any resolution), and per pixel the distance to the nearest "
        "(F1) or second nearest (F2) point, or their difference.",
        epilog=EPILOG)
    p.add_argument("--cells", type=_cells, default=(8, 8), metavar="N|NXxNY",
                   help="grid cells across the image, one feature point each (default 8)")
    p.add_argument("--feature", choices=["f1", "f2", "f2-f1", "f1+f2", "f1*f2", "f1/f2", "cell"],
                   default="f1",
                   help="f1: nearest point; f2: second nearest; f2-f1: their difference "
                   "(cell borders); f1+f2, f1*f2, f1/f2; cell: a random value per cell "
                   "(default f1)")
    p.add_argument("--metric", choices=["euclidean", "manhattan", "chebyshev"],
                   default="euclidean", help="distance metric (default euclidean)")
    p.add_argument("--search", choices=["exact", "3x3", "5x5", "brute"], default="exact",
                   help="exact (default): 3x3 plus only the ring cells that can be closer; "
                   "3x3: the article's; 5x5: its fix; brute: every point")
    p.add_argument("--jitter", type=float, default=1.0,
                   help="how far points stray from cell centres, 0..1 of a cell (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the point hash (default 0)")
    p.add_argument("--no-tile", dest="tileable", action="store_false",
                   help="do not wrap cell indices (by default the texture tiles)")
    p.add_argument("--raw", action="store_true",
                   help="write raw distances in cell units (float files only) instead of 0..1")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from gpgpu_fx.effects.cellular import cellular
    from gpgpu_fx.io import write_image

    require_float_file(args, "writes distances in cell units")
    w, h = args.size
    img = cellular((h, w), args.cells, args.feature, args.metric, args.jitter, args.search,
                   args.tileable, args.seed, normalize=not args.raw)
    write_image(args.output, img, channels=["Y"], **write_kwargs(args))
    return 0
