"""`gpgpu-fx mlaa IN -o OUT`: morphological antialiasing of an image."""

from __future__ import annotations

import argparse

from ..common import add_output, add_view_args, read_views, write_views

EPILOG = """examples:
  gpgpu-fx mlaa frame.png -o frame_aa.png
  gpgpu-fx mlaa frame.png -o edges.png --show-edges        # green H, blue V, red both
  gpgpu-fx mlaa render.exr -o aa.exr --edges luma --threshold 24
  gpgpu-fx mlaa gbuffer.exr -o aa.exr --edges depth --depth-channel Z --channels R,G,B
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "mlaa", help="morphological antialiasing (MLAA) of an aliased image",
        description="Morphological antialiasing (Reshetov 2009, after Intel's CPU MLAA article): "
        "find discontinuities, recognise L, Z and U shapes and blend across them by trapezoid "
        "areas. 8-bit and float images; float data keeps its scale (never clipped), with its "
        "threshold read on the display scale where 1.0 = 255.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="IN", help="input image (PNG, JPEG, TIFF, EXR, ...)")
    add_output(p)
    p.add_argument("--threshold", type=float, default=16.0, metavar="T",
                   help="discontinuity threshold on the 0-255 display scale (default 16, the "
                   "article's; float images: a difference d counts as 255*d)")
    p.add_argument("--edges", choices=["color", "luma", "depth"], default="color",
                   help="what makes a discontinuity: any RGB component (color, default), "
                   "BT.601 luma, or a depth channel (depth, see --depth-channel)")
    p.add_argument("--depth-channel", metavar="Z", default=None,
                   help="depth channel for --edges depth, from IN (default: Z)")
    p.add_argument("--depth-threshold", type=float, default=0.1, metavar="REL",
                   help="relative depth difference that makes a discontinuity (default 0.1)")
    p.add_argument("--show-edges", action="store_true",
                   help="write the debug view instead: green where a horizontal discontinuity "
                   "was found, blue for vertical, red for both, other pixels unchanged")
    p.add_argument("--max-search", type=int, default=64, metavar="N",
                   help="maximum search length in pixels along an edge (default 64)")
    p.add_argument("--no-refine", action="store_true",
                   help="turn off the stitching refinement (it only changes already soft steps)")
    p.add_argument("--colorspace", metavar="NAME", default=None,
                   help="the input's colour space (an OpenColorIO name: lin_rec709, ACEScg, sRGB, ...); "
                   "default: the file's oiio:ColorSpace. Edges are then found on the display-referred "
                   "image (sRGB, clipped), blending stays on the input's values")
    p.add_argument("--mode", choices=["fit", "article"], default="fit",
                   help="fit (default): thin lines, corners and fitted staircases; article: the "
                   "Intel article's algorithm")
    p.add_argument("--channels", metavar="R,G,B",
                   help="colour channels to use (names or a layer prefix); default: R, G, B (and "
                   "A) when the file has them, else all channels (1 to 4)")
    add_view_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from gpgpu_fx.effects.mlaa import mlaa
    from gpgpu_fx.errors import UsageError

    if args.depth_channel is not None and args.edges != "depth":
        raise UsageError("--depth-channel needs --edges depth")
    views = read_views(args.input, args.channels, "mlaa", args.part, args.view)
    results = []
    for v in views:
        img = v.image
        depth = None
        if args.edges == "depth":
            depth = np.asarray(v.channel(args.depth_channel or "Z"), np.float32)
            if depth.ndim != 2:
                raise UsageError(f"--depth-channel must name one channel, got {depth.shape[2]}")
        # the effect runs uint16 as float 0-1, finds edges on the tagged colour space and
        # passes the image's metadata on (channel names R, G, B for a gray image's edges)
        results.append(mlaa(img, threshold=args.threshold, edges=args.edges, depth=depth,
                            show_edges=args.show_edges, max_search=args.max_search,
                            refine=not args.no_refine, depth_threshold=args.depth_threshold,
                            mode=args.mode, colorspace=args.colorspace))
    write_views(args, views, results)
    return 0
