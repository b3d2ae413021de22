"""`gpgpu-fx bench`: speed-vs-accuracy measurements, printed and charted."""

from __future__ import annotations

import argparse

from ..common import command_parser, parse_size

EPILOG = """examples:
  gpgpu-fx bench grayscale                       # 4K RGBA8, table only
  gpgpu-fx bench grayscale --size 1920x1080 --json out.json --chart out.png
  gpgpu-fx bench --all --chart charts/ --json bench.json   # every effect, one chart each

Times are the best of --repeat runs: device time from OpenCL profiling events, end to end
(numpy in, numpy out) by the wall clock. Baselines (numpy reference, OpenCV, FastNoise Lite
where installed) are measured in the same run; compare ratios, not absolute times, on a
shared machine.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = command_parser(sub, "bench", help="measure speed against accuracy for effects",
                       description="Measure device time, end-to-end time and error against "
                       "the reference or ground truth for each effect's settings, beside "
                       "baselines measured in the same run.", epilog=EPILOG)
    p.add_argument("effects", nargs="*", metavar="EFFECT",
                   help="effects to measure (default with --all: every one)")
    p.add_argument("--all", action="store_true", help="measure every effect")
    p.add_argument("--size", type=parse_size, default=(3840, 2160), metavar="WxH",
                   help="frame size for image effects (default 3840x2160)")
    p.add_argument("--repeat", type=int, default=7, help="timed runs per setting (default 7)")
    p.add_argument("--quick", action="store_true",
                   help="few settings on small frames (a smoke run, not for figures)")
    p.add_argument("--json", metavar="FILE", help="write every row as JSON")
    p.add_argument("--chart", metavar="PNG|DIR",
                   help="a .png gets all speed-vs-accuracy charts in one figure; a folder gets "
                   "one chart per effect plus failure-mode charts")
    p.add_argument("--list", action="store_true", help="list the effects that have benchmarks")
    p.set_defaults(func=run)


def _fmt(v, digits=3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e5):
            return f"{v:.2e}"
        return f"{v:.{digits}g}" if abs(v) < 1 else f"{v:.{digits + 1}g}"
    return str(v)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from gpgpu_fx import bench
    from gpgpu_fx.errors import UsageError

    console = Console()
    # piped or redirected: complete plain lines a reader (or grep) gets whole, not a table
    # wrapped to 80 columns
    plain = not console.is_terminal
    say = (lambda text, style="": print(text, flush=True)) if plain else \
        (lambda text, style="": console.print(f"[{style}]{text}[/{style}]" if style else text))
    if args.list:
        for name in sorted(bench.available()):
            print(name)
        return 0
    if not args.effects and not args.all:
        raise UsageError("name the effects to measure or pass --all (see --list)")
    ctx = bench.BenchContext(width=args.size[0], height=args.size[1], repeat=args.repeat,
                             quick=args.quick)
    rows: list = []
    failed: list[str] = []
    for name in bench.names([] if args.all else args.effects):
        say(f"measuring {name} ...", "bold")
        try:
            got = bench.run_one(name, ctx)
        except Exception as exc:  # noqa: BLE001 - one broken bench must not lose the others
            failed.append(name)
            say(f"bench {name} failed: {type(exc).__name__}: {exc}", "red")
            continue
        rows.extend(got)
        if plain:
            _lines(name, got, ctx)
        else:
            _table(console, name, got, ctx)
    for n in ctx.notes:
        say(f"note: {n}")
    if args.json:
        bench.write_json(rows, ctx, args.json)
        say(f"wrote {args.json}")
    if args.chart:
        for p in bench.chart(rows, ctx, args.chart):
            say(f"wrote {p}")
    if failed:
        say(f"{len(failed)} bench(es) failed: {', '.join(failed)}", "red")
        return 1
    return 0


def _notes(r) -> str:
    return ", ".join(f"{k}={_fmt(v)}" for k, v in r.extra.items())


def _lines(eff: str, rows: list, ctx) -> None:
    """One line per setting with all its figures, for a pipe or a log file."""
    print(f"{eff} ({ctx.width}x{ctx.height})")
    for r in rows:
        figs = [f"{what} {_fmt(v)} ms" for what, v in (("device", r.device_ms), ("end-to-end", r.e2e_ms))
                if v is not None]
        if r.error is not None:
            figs.append(f"error {_fmt(r.error)}" + (f" ({r.error_name})" if r.error_name else ""))
        if r.extra:
            figs.append(_notes(r))
        print(f"  {r.setting}{' [baseline]' if r.baseline else ''}: {'; '.join(figs)}", flush=True)


def _table(console, eff: str, rows: list, ctx) -> None:
    from rich.table import Table

    t = Table(title=f"{eff} ({ctx.width}x{ctx.height})")
    for col in ("setting", "device ms", "end-to-end ms", "error", "error measure", "notes"):
        t.add_column(col, justify="left" if col in ("setting", "error measure", "notes") else "right")
    for r in rows:
        t.add_row(("[dim]" if r.baseline else "") + r.setting, _fmt(r.device_ms), _fmt(r.e2e_ms),
                  _fmt(r.error), r.error_name, _notes(r))
    console.print(t)
