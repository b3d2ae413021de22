"""The ``gpgpu-fx`` command: a thin layer over the library.

Subcommands are discovered from ``gpgpu_fx.cli.commands``: each module there defines
``register(subparsers)``, adding a parser whose ``func(args) -> int`` runs it. Errors a
user can cause print one line and exit 1 (processing) or 2 (usage); set
``GPGPU_FX_DEBUG=1`` to see the traceback of an unexpected failure.

SIGINT, SIGTERM and SIGHUP stop a run at once: the temporary files this process was
writing are removed (finished outputs stay), one "interrupted" line is printed, and the
exit status is 130, 143 or 129.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import signal
import sys

from gpgpu_fx import __version__
from gpgpu_fx.errors import BuildError, GpgpuFxError, Interrupted

_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


def _on_signal(signum, frame) -> None:
    from gpgpu_fx.io import abandon_writes

    abandon_writes()  # first: no temporary outlives the exception's way up
    raise Interrupted(signum)


def _install_signal_handlers() -> dict:
    """Our handlers for the run; returns the previous ones (restored after ``main``)."""
    old = {}
    for s in _SIGNALS:
        try:
            prev = signal.getsignal(s)
            if prev is not signal.SIG_IGN:  # nohup: keep ignoring
                signal.signal(s, _on_signal)
                old[s] = prev
        except (ValueError, OSError):  # not the main thread (embedded use): leave them
            pass
    return old


def _exit_interrupted(exc: BaseException) -> None:
    """Remove our temporaries, say so in one line, and leave now: worker threads and a
    running kernel must not delay the exit."""
    for s in _SIGNALS:
        try:
            signal.signal(s, signal.SIG_IGN)  # a second Ctrl-C must not interrupt the clean-up
        except (ValueError, OSError):
            pass
    from gpgpu_fx.io import abandon_writes

    abandon_writes()
    code = exc.exit_code if isinstance(exc, Interrupted) else 130
    text = str(exc) if isinstance(exc, Interrupted) else "interrupted (SIGINT)"
    try:
        sys.stdout.flush()
    except Exception:  # noqa: BLE001 - a closed pipe must not hide the message
        pass
    print(f"{PROG}: {text}", file=sys.stderr, flush=True)
    os._exit(code)

PROG = "gpgpu-fx"


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (exit 2): the error, and where the help is."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    from . import commands

    parser = _Parser(
        prog=PROG,
        description="OpenCL post-effects and image processing on PoCL or any OpenCL device.",
        epilog="Run `gpgpu-fx COMMAND --help` for each command's options. "
        "Select a device with --device or GPGPU_FX_DEVICE (see `gpgpu-fx devices`).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument(
        "--device",
        metavar="SPEC",
        help="OpenCL device: index or substring of 'platform / device' (default: PoCL CPU)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for mod in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if not mod.name.startswith("_"):
            importlib.import_module(f"{commands.__name__}.{mod.name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    old = _install_signal_handlers()
    try:
        return _main(argv)
    except KeyboardInterrupt as exc:  # Interrupted, or Ctrl-C before our handler was set
        _exit_interrupted(exc)
        return 130  # not reached
    finally:
        for s, h in old.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        if args.device is not None:
            from gpgpu_fx.runtime import set_default_device

            os.environ["GPGPU_FX_DEVICE"] = args.device  # worker processes inherit it
            set_default_device(args.device)
        return int(args.func(args) or 0)
    except GpgpuFxError as exc:
        msg = str(exc).strip()
        first, _, rest = msg.partition("\n")
        print(f"{PROG}: error: {first}", file=sys.stderr)
        if rest and (isinstance(exc, BuildError) or os.environ.get("GPGPU_FX_DEBUG")):
            print(rest, file=sys.stderr)  # a build log is the one multi-line error worth showing
        return exc.exit_code
    except RecursionError as exc:  # a pathological input nested too deep
        print(f"{PROG}: error: input nested too deeply ({exc})", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"{PROG}: error: out of memory; try a smaller image or fewer frames in flight",
              file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - never a traceback for users
        if os.environ.get("GPGPU_FX_DEBUG"):
            raise
        print(f"{PROG}: error: {type(exc).__name__}: {exc} (set GPGPU_FX_DEBUG=1 for details)",
              file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
