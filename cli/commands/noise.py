"""`gpgpu-fx noise -o OUT`: procedural noise images (a noise description: type, fractal,
warp), Moving-Noise gradient fBm, and moving-noise sequences."""

from __future__ import annotations

import argparse

from ..common import require_float_file, texture_parser, write_kwargs

from gpgpu_fx._noise_tables import FRACTALS, LATTICE_TYPES, WARPS

TYPES = LATTICE_TYPES + ("cellular",)

EPILOG = """examples:
  gpgpu-fx noise -o n.png --type opensimplex2 --fractal ridged --octaves 5 --warp progressive
  gpgpu-fx noise -o v.exr --type value_cubic --frequency 0.02 --fractal fbm --tileable --raw
  gpgpu-fx noise -o c.png --type cellular --cellular-return f2-f1 --warp single --warp-amp 40
  gpgpu-fx noise -o noise.png --size 512x512 --scale 32
  gpgpu-fx noise -o clouds.exr --size 1024x1024 --scale 128 --octaves 6 --tileable --seed 1
  gpgpu-fx noise --dynamic -o 'out/noise.#.png' --frames 1-100 --scale 24

--type (or --fractal, --warp, --frequency) renders a noise description (gpgpu_fx.Noise);
without them the command writes the Moving Noise gradient set's fBm (gpgpu_fx.perlin).
Values in [-1, 1] are written as 0..1 ((n + 1) / 2), so 8-bit files get 0-255; --raw keeps
[-1, 1] in float files (EXR, TIFF). With --dynamic, frame N is the table after N time steps;
OUT's frame number follows oiiotool: '#' is four digits ('noise.#.png' = noise.0001.png),
'@' one digit, or printf style %04d.
"""


def _offset(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"offset must look like 12.5,-3, not {text!r}") from None
    return x, y


def register(sub: argparse._SubParsersAction) -> None:
    p = texture_parser(
        sub, "noise", help="gradient noise images (fBm, tileable) and moving-noise frame sequences",
        description="Write 2D gradient noise (the 'Moving Noise' gradient set "
        "{(±1,±2),(±2,±1)}, normalised to [-1, 1]) as fBm over octaves, optionally tileable; "
        "or, with --dynamic, a sequence of moving-noise frames whose gradient scales walk "
        "0..7..0 on seeded coin tosses.",
        epilog=EPILOG)
    p.add_argument("--type", choices=TYPES, default=None,
                   help="noise type of a description (default opensimplex2 when --fractal, "
                   "--warp or --frequency is given)")
    p.add_argument("--frequency", type=float, default=None,
                   help="lattice cells per pixel of the first octave (default 1/--scale)")
    p.add_argument("--fractal", choices=FRACTALS, default=None,
                   help="fractal of a description: none, fbm, ridged, pingpong (default none)")
    p.add_argument("--weighted-strength", type=float, default=0.0,
                   help="0..1: loud octaves damp the next ones (default 0)")
    p.add_argument("--ping-pong-strength", type=float, default=2.0,
                   help="ping-pong fold scale (default 2)")
    p.add_argument("--warp", choices=WARPS, default=None,
                   help="domain warp: none, single, progressive, independent (default none)")
    p.add_argument("--warp-type", choices=LATTICE_TYPES, default="opensimplex2",
                   help="noise that displaces the coordinates (default opensimplex2)")
    p.add_argument("--warp-amp", type=float, default=30.0,
                   help="largest displacement in pixels (default 30)")
    p.add_argument("--warp-frequency", type=float, default=None,
                   help="frequency of the warp (default --frequency)")
    p.add_argument("--warp-octaves", type=int, default=3,
                   help="octaves of a progressive or independent warp (default 3)")
    p.add_argument("--cellular-return", default="f1",
                   help="--type cellular: f1, f2, f2-f1, f1+f2, f1*f2, f1/f2, cell (default f1)")
    p.add_argument("--jitter", type=float, default=1.0,
                   help="--type cellular: point jitter 0..1 (default 1)")
    p.add_argument("--scale", type=float, default=32.0,
                   help="pixels per lattice cell of the first octave: the feature size (default 32)")
    p.add_argument("--octaves", type=int, default=None,
                   help="octaves, 1..16 (default 1; 3 for a description's fractal)")
    p.add_argument("--lacunarity", type=float, default=2.0,
                   help="frequency factor from one octave to the next (default 2)")
    p.add_argument("--gain", type=float, default=0.5,
                   help="amplitude factor from one octave to the next (default 0.5)")
    p.add_argument("--seed", type=int, default=0,
                   help="0: Perlin's permutation; others a seeded shuffle (and, with --dynamic, "
                   "the seed of every coin toss) (default 0)")
    p.add_argument("--tileable", action="store_true",
                   help="make the image wrap; cells per image are rounded to whole numbers")
    p.add_argument("--offset", type=_offset, default=(0.0, 0.0), metavar="X,Y",
                   help="pixel offset of the image origin, to join tiles (default 0,0)")
    p.add_argument("--raw", action="store_true",
                   help="write the values in [-1, 1] as they are (float files only) instead of 0..1")
    p.add_argument("--dynamic", action="store_true",
                   help="moving noise: write one file per frame of --frames (OUT needs # padding)")
    p.add_argument("--frames", default="1-100", metavar="SPEC",
                   help="frames for --dynamic: 1-100, 1-100x2, 1,5,10 (default 1-100)")
    p.set_defaults(func=run)


def _to_file(img, raw: bool):
    return img if raw else (img + 1.0) * 0.5


def _description(args: argparse.Namespace):
    from gpgpu_fx.effects.procedural import Noise

    frequency = args.frequency if args.frequency is not None else 1.0 / args.scale
    return Noise(type=args.type or "opensimplex2", frequency=frequency, seed=args.seed,
                 fractal=args.fractal or "none", octaves=args.octaves or 3,
                 lacunarity=args.lacunarity, gain=args.gain,
                 weighted_strength=args.weighted_strength,
                 ping_pong_strength=args.ping_pong_strength, warp=args.warp or "none",
                 warp_type=args.warp_type, warp_amp=args.warp_amp,
                 warp_frequency=args.warp_frequency, warp_octaves=args.warp_octaves,
                 tileable=args.tileable, cellular_return=args.cellular_return,
                 jitter=args.jitter)


def run(args: argparse.Namespace) -> int:
    from gpgpu_fx.errors import UsageError
    from gpgpu_fx.io import write_image

    w, h = args.size
    described = any(v is not None for v in (args.type, args.fractal, args.warp, args.frequency))
    if described and not args.dynamic:
        desc = _description(args)
        img = desc.image((h, w), offset=args.offset)
        if desc.type == "cellular":
            require_float_file(args, "writes cellular distances as they are")
            if not args.raw:  # the cellular command's 0..1 normalisation
                lo, hi = float(img.min()), float(img.max())
                img = (img - lo) / (hi - lo) if hi > lo else img * 0
            write_image(args.output, img, channels=["Y"], **write_kwargs(args))
            return 0
        require_float_file(args, "keeps values in [-1, 1]")
        write_image(args.output, _to_file(img, args.raw), channels=["Y"], **write_kwargs(args))
        return 0
    if described:
        raise UsageError("--dynamic is moving noise: drop --type, --fractal, --warp and --frequency")
    params = dict(octaves=args.octaves or 1, lacunarity=args.lacunarity, gain=args.gain,
                  seed=args.seed, tileable=args.tileable, offset=args.offset)
    require_float_file(args, "keeps values in [-1, 1]")
    if not args.dynamic:
        from gpgpu_fx.effects.noise import perlin

        write_image(args.output, _to_file(perlin((h, w), args.scale, **params), args.raw),
                    channels=["Y"], **write_kwargs(args))
        return 0

    from gpgpu_fx.effects.noise import DynamicNoise
    from gpgpu_fx.pipeline import frames as F

    if not F.has_placeholder(args.output):
        raise UsageError(f"--dynamic writes one file per frame: put a frame number in -o, "
                         f"e.g. 'out/noise.#.png' (# = 4 digits), not {args.output!r}")
    seq = F.pattern(args.output, "-o")
    frames = F.parse_frames(args.frames)
    if frames[0] < 0:
        raise UsageError(f"moving noise starts at frame 0; --frames {args.frames!r} goes below")
    dn = DynamicNoise((h, w), args.scale, **params)
    for f in frames:
        dn.step(f - dn.time)
        write_image(seq.path(f), _to_file(dn.image(), args.raw), channels=["Y"], **write_kwargs(args))
    print(f"wrote {len(frames)} frames: {seq.path(frames[0])} .. {seq.path(frames[-1])}")
    return 0
