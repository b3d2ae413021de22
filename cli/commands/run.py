"""`gpgpu-fx run PIPELINE.toml IN... -o OUT`: run a pipeline of effects on one frame."""

from __future__ import annotations

import argparse

from ..common import add_write_options, command_parser

EPILOG = """examples:
  gpgpu-fx run samples/pipelines/ssao_composite_mlaa.toml shot.exr -o out.exr --stats
  gpgpu-fx run samples/pipelines/grayscale_mlaa.toml photo.png -o out.png --set aa.threshold=8
  gpgpu-fx run pipe.toml gbuffer.exr beauty.exr -o out.exr   # inputs with file = 1 read beauty.exr
  gpgpu-fx run pipe.toml shot.exr -o ao.exr --only ao --explain

The pipeline file lists [inputs.NAME] (channels/part of an input file), [nodes.NAME]
(effect, inputs, params) and [[outputs]] (source, channels, file); see
samples/pipelines/ and the gpgpu_fx.pipeline docs. Only the nodes the requested
outputs need run, and only the channels they use are read.
"""


def add_pipeline_args(p: argparse.ArgumentParser) -> None:
    """Options `run` and `batch` share."""
    p.add_argument("pipeline", metavar="PIPELINE.toml", help="pipeline file (TOML)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="override a node parameter (value parsed as TOML: 8, 1.5, true, [2, 2], "
                   "or a bare word); repeatable")
    p.add_argument("--only", action="append", default=None, metavar="OUTPUT",
                   help="write only this output (by output name or source); repeatable; default: all")
    p.add_argument("--stats", action="store_true",
                   help="print per-node device time, bytes moved host<->device and peak device memory")


def add_write_args(p: argparse.ArgumentParser) -> None:
    """oiiotool's -d and --compression, for every output file of a pipeline."""
    add_write_options(p, "every output file")


def load_pipeline(args: argparse.Namespace):
    """The pipeline with --set, -d and --compression applied, validated."""
    from gpgpu_fx.pipeline import Pipeline

    pipe = Pipeline.from_toml(args.pipeline)
    for s in args.sets:
        pipe.set(s)
    pipe.set_write(dtype=getattr(args, "data_format", None), compression=getattr(args, "compression", None))
    pipe.plan(args.only)
    return pipe


def note_views(pipe, paths, outputs=None) -> None:
    """Say on stderr which part an input reads when its file holds several views and the
    pipeline does not name one (``--set NAME.part=...`` picks another)."""
    import sys

    from gpgpu_fx.errors import GpgpuFxError
    from gpgpu_fx.io import image_info, resolve_channels

    for name in pipe.plan(outputs).inputs:
        d = pipe.inputs[name]
        if d.part is not None or d.file >= len(paths):
            continue
        try:
            info = image_info(paths[d.file])
            views = [p.view for p in info.parts if p.view]
            if len(set(views)) < 2:
                continue
            pi, _ = resolve_channels(paths[d.file], d.channels, None)
        except GpgpuFxError:
            continue  # the run itself reports it
        part = info.parts[pi]
        print(f"note: input {name!r} reads part {pi} {part.name!r} (view {part.view!r}) of "
              f"{paths[d.file]}; pick another view's part with --set {name}.part=NAME",
              file=sys.stderr)


def register(sub: argparse._SubParsersAction) -> None:
    p = command_parser(
        sub, "run", help="run a pipeline of effects (TOML) on one frame",
        description="Run a pipeline of effects on one frame: read the channels its inputs name "
        "from IN (several files when inputs say file = 1, 2, ...), run the nodes the outputs "
        "need with every intermediate kept on the OpenCL device, and write the outputs "
        "(atomically: a temporary name, then rename).",
        epilog=EPILOG)
    add_pipeline_args(p)
    p.add_argument("inputs", nargs="+", metavar="IN", help="input image file(s)")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output file for outputs with the default file = \"{out}\"; other "
                   "outputs' file templates use its {dir}, {stem}, {ext}")
    add_write_args(p)
    p.add_argument("--explain", action="store_true", help="print the schedule (nodes run, inputs read)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    pipe = load_pipeline(args)
    note_views(pipe, args.inputs, args.only)
    if args.explain:
        print(pipe.plan(args.only).explain())
    res = pipe.run_files(args.inputs, args.output, outputs=args.only)
    if args.stats:
        print(res.stats.format())
    return 0
