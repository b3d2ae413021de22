"""`gpgpu-fx batch PIPELINE.toml 'in/shot.#.exr' -o 'out/shot.#.exr' --frames 1-100x2`."""

from __future__ import annotations

import argparse
import sys

from ..common import parse_number, command_parser
from .run import add_pipeline_args, add_write_args, load_pipeline, note_views

EPILOG = """examples:
  gpgpu-fx batch samples/pipelines/ssao_composite_mlaa.toml 'in/shot.#.exr' \\
      -o 'out/shot.#.exr' --frames 1-100x2
  gpgpu-fx batch pipe.toml 'in/shot.%04d.exr' -o 'out/shot.%04d.exr' --resume
  gpgpu-fx batch pipe.toml 'in/shot.#.exr' -o 'out/shot.#.exr' --scheduler dask --workers 4
  gpgpu-fx batch pipe.toml 'in/shot.#.exr' -o 'out/shot.#.exr' --scheduler tcp://farm:8786
  gpgpu-fx batch pipe.toml 'in/shot.#.exr' -o 'out/shot.#.exr' -d half --compression dwaa

Frame placeholders as oiiotool: # is four digits (shot.#.exr is shot.0001.exr), @ is one
digit (shot.@@@.exr is shot.001.exr), or printf %04d. Frame sets: 1-100, 1-100x2 (every
second), 1,5,10-20. Without --frames, the frames of the first input pattern found on disk.
Outputs keep their sources' pixel type (half stays half), data and display windows and
metadata. Each is written to a temporary name of this run, checked and renamed, so an
interrupted batch (Ctrl-C, SIGTERM) leaves no partial file and a failed write (a full
disk) fails its frame; rerun with --resume to do only the frames whose outputs are
missing or do not read back. Two batches may write into one folder. A bad frame is
reported and the rest go on; the exit status is 1 when any frame failed.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = command_parser(
        sub, "batch", help="run a pipeline over a frame sequence (threads or Dask)",
        description="Run a pipeline over a sequence of frames. Locally, reader threads, the "
        "OpenCL device and writer threads work on different frames at once; with "
        "--scheduler, frames are spread over a Dask cluster (one OpenCL context per worker, "
        "PoCL threads limited to the worker's share of the cores).",
        epilog=EPILOG)
    add_pipeline_args(p)
    p.add_argument("inputs", nargs="+", metavar="IN_PATTERN",
                   help="input frame pattern(s), e.g. 'in/shot.#.exr' (# = 4 digits); quote them")
    p.add_argument("-o", "--output", required=True, metavar="OUT_PATTERN",
                   help="output frame pattern, e.g. 'out/shot.#.exr'")
    add_write_args(p)
    p.add_argument("--frames", metavar="SET", help="frames to do: 1-100, 1-100x2, 1,5,10-20 "
                   "(default: the input frames found on disk)")
    p.add_argument("--resume", action="store_true",
                   help="skip frames whose outputs exist and read back whole")
    p.add_argument("--scheduler", default="local", metavar="local|dask|tcp://HOST:PORT",
                   help="local: threads in this process (default); dask: start a local Dask "
                   "cluster; tcp://HOST:PORT: use a running Dask scheduler")
    p.add_argument("--workers", type=_at_least_one, metavar="N",
                   help="worker processes of --scheduler dask (default: one per core)")
    p.add_argument("--in-flight", type=_at_least_one, default=4, metavar="N",
                   help="frames read ahead of the device, and frames waiting to be written (default 4)")
    p.add_argument("--readers", type=_at_least_one, default=2, metavar="N", help="reader threads (default 2)")
    p.add_argument("--writers", type=_at_least_one, default=3, metavar="N",
                   help="writer threads (default 3: compressing an EXR costs about twice reading it)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _at_least_one(text: str) -> int:
    v = parse_number(text, int, "a whole number")
    if not 1 <= v <= 1024:
        raise argparse.ArgumentTypeError(f"{text!r} must be from 1 to 1024")
    return v


def _progress(total: int, enabled: bool):
    from rich.console import Console
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, ProgressColumn,
                               TextColumn, TimeElapsedColumn, TimeRemainingColumn)
    from rich.text import Text

    class Rate(ProgressColumn):
        def render(self, task) -> Text:
            speed = task.finished_speed or task.speed
            return Text("-- frames/s" if speed is None else f"{speed:.2f} frames/s")

    console = Console(stderr=True)
    prog = Progress(TextColumn("[bold]frames"), BarColumn(), MofNCompleteColumn(), Rate(),
                    TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), console=console,
                    disable=not enabled or not console.is_terminal)
    return prog, prog.add_task("frames", total=total)


def _check_channels(pipe, tasks) -> None:
    """Channels missing from the first readable frame fail the batch at once (one line),
    rather than every frame; a damaged frame is left to the per-frame report."""
    from pathlib import Path

    from gpgpu_fx.errors import ImageIOError

    first = next((t for t in tasks if all(Path(p).is_file() for p in t.inputs)), None)
    if first is not None:
        try:
            pipe.check_files(first.inputs, pipe.plan().inputs)
        except ImageIOError:
            return
        note_views(pipe, first.inputs)


def run(args: argparse.Namespace) -> int:
    from gpgpu_fx.pipeline import batch as B

    pipe = load_pipeline(args)
    if args.only:
        pipe.outputs = [o for o in pipe.outputs if o.key in args.only]
        pipe.plan()
    tasks = B.expand(args.inputs, args.output, args.frames)
    _check_channels(pipe, tasks)
    prog, tid = _progress(len(tasks), not args.no_progress)

    def on_frame(r) -> None:
        prog.advance(tid)
        if r.status == "failed" and not prog.disable:
            prog.console.print(f"frame {r.frame} failed: {r.error}")

    with prog:
        if args.scheduler == "local":
            summary = B.run_local(pipe, tasks, resume=args.resume, in_flight=args.in_flight,
                                  readers=args.readers, writers=args.writers, on_frame=on_frame)
        else:
            summary = B.run_dask(pipe, tasks, args.scheduler, args.workers, resume=args.resume,
                                 on_frame=on_frame)
    print(summary.format())
    if args.stats:
        from gpgpu_fx.pipeline.schedule import RunStats

        total = RunStats()
        done = [r for r in summary.results if r.stats is not None]
        for r in done:
            total.merge(r.stats)
        total.peak_bytes = max(total.peak_bytes, summary.peak_bytes)
        if done:
            print(total.format(frames=len(done)))
    sys.stdout.flush()
    return summary.exit_code
