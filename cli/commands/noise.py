"""`gpgpu-fx noise -o OUT`: procedural noise images (a noise description: type, fractal,
warp), Moving-Noise gradient fBm, and moving-noise sequences."""

from __future__ import annotations

import argparse

from ..common import require_float_file, texture_parser, write_kwargs

from gpgpu_fx._noise_tables import (CELLULAR_FEATURES, CELLULAR_METRICS, FRACTALS,
                                    LATTICE_TYPES, WARPS)

TYPES = LATTICE_TYPES + ("cellular",)

EPILOG = """examples:
  gpgpu-fx noise -o n.png --type opensimplex2 --fractal ridged --octaves 5 --warp progressive
  gpgpu-fx noise -o v.exr --type value_cubic --frequency 0.02 --fractal fbm --tileable --raw
  gpgpu-fx noise -o c.png --type cellular --cellular-return f2-f1 --warp single --warp-amp 40
  gpgpu-fx noise -o s.exr --type opensimplex2s --fractal fbm --z 12.5 --raw
  gpgpu-fx noise -o noise.png --size 512x512 --scale 32
  gpgpu-fx noise -o clouds.exr --size 1024x1024 --scale 128 --octaves 6 --tileable --seed 1
  gpgpu-fx noise --dynamic -o 'out/noise.#.png' --frames 1-100 --scale 24

--type (or --fractal, --warp, --frequency, --z) renders a noise description (gpgpu_fx.Noise);
--z renders the z slice of its 3D noise (animate by stepping z);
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


# (flag, type or choices, default, help) of the valued options
_OPTIONS = (
    ("--type", TYPES, None, "noise type of a description (default opensimplex2 when --fractal, "
     "--warp, --frequency or --z is given)"),
    ("--frequency", float, None, "lattice cells per pixel of the first octave (default 1/--scale)"),
    ("--z", float, None, "render a slice of the 3D noise at this z (pixel units; a description)"),
    ("--fractal", FRACTALS, None, "fractal of a description: none, fbm, ridged, pingpong "
     "(default none)"),
    ("--weighted-strength", float, 0.0, "0..1: loud octaves damp the next ones (default 0)"),
    ("--ping-pong-strength", float, 2.0, "ping-pong fold scale (default 2)"),
    ("--warp", WARPS, None, "domain warp: none, single, progressive, independent (default none)"),
    ("--warp-type", LATTICE_TYPES, "opensimplex2", "noise that displaces the coordinates "
     "(default opensimplex2)"),
    ("--warp-amp", float, 30.0, "largest displacement in pixels (default 30)"),
    ("--warp-frequency", float, None, "frequency of the warp (default --frequency)"),
    ("--warp-octaves", int, 3, "octaves of a progressive or independent warp (default 3)"),
    ("--cellular-return", CELLULAR_FEATURES, "f1", "--type cellular: the feature (default f1)"),
    ("--cellular-metric", CELLULAR_METRICS, "euclidean", "--type cellular: the distance "
     "(default euclidean)"),
    ("--jitter", float, 1.0, "--type cellular: point jitter 0..1 (default 1)"),
    ("--scale", float, 32.0, "pixels per lattice cell of the first octave: the feature size "
     "(default 32)"),
    ("--octaves", int, None, "octaves, 1..16 (default 1; 3 for a description's fractal)"),
    ("--lacunarity", float, 2.0, "frequency factor from one octave to the next (default 2)"),
    ("--gain", float, 0.5, "amplitude factor from one octave to the next (default 0.5)"),
    ("--seed", int, 0, "0: Perlin's permutation; others a seeded shuffle (and, with --dynamic, "
     "the seed of every coin toss) (default 0)"),
)


def register(sub: argparse._SubParsersAction) -> None:
    p = texture_parser(
        sub, "noise", help="gradient noise images (fBm, tileable) and moving-noise frame sequences",
        description="Write 2D gradient noise (the 'Moving Noise' gradient set "
        "{(±1,±2),(±2,±1)}, normalised to [-1, 1]) as fBm over octaves, optionally tileable; "
        "or, with --dynamic, a sequence of moving-noise frames whose gradient scales walk "
        "0..7..0 on seeded coin tosses.",
        epilog=EPILOG)
    for flag, kind, default, text in _OPTIONS:
        kw = {"choices": kind} if isinstance(kind, tuple) else {"type": kind}
        p.add_argument(flag, default=default, help=text, **kw)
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
                 cellular_metric=args.cellular_metric, jitter=args.jitter)


def run(args: argparse.Namespace) -> int:
    from gpgpu_fx.errors import UsageError
    from gpgpu_fx.io import write_image

    w, h = args.size
    described = any(v is not None
                    for v in (args.type, args.fractal, args.warp, args.frequency, args.z))
    if described and not args.dynamic:
        desc = _description(args)
        if args.z is None:
            img = desc.image((h, w), offset=args.offset)
        else:  # one slice of the volume: voxel centres at z
            img = desc.image((1, h, w), offset=(*args.offset, args.z - 0.5))[0]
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
        raise UsageError("--dynamic is moving noise: drop --type, --fractal, --warp, --frequency "
                         "and --z")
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
