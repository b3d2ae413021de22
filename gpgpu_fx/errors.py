"""Error types with the one-line messages the CLI prints.

Every error a user can cause (bad file, unknown channel, bad parameter, no device) is a
:class:`GpgpuFxError`; the CLI prints ``str(err)`` on one line and exits with
``err.exit_code``: 2 for usage errors (a bad argument, parameter, pipeline file or
frame set), 1 for processing errors (a file that cannot be read or written, a missing
channel, no device). A signal ends a run with :class:`Interrupted` (exit 128 + the
signal number: 130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP).
"""

from __future__ import annotations

import signal as _signal


class GpgpuFxError(Exception):
    """Base class of errors meant for the user: one clear line, no traceback."""

    exit_code = 1


class UsageError(GpgpuFxError, ValueError):
    """Bad arguments or parameters (exit status 2)."""

    exit_code = 2


class ImageIOError(GpgpuFxError, OSError):
    """A file could not be read or written (missing, unreadable, damaged)."""


class ChannelError(GpgpuFxError, KeyError):
    """A requested channel or part is not in the file; the message lists what is."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class NoDeviceError(GpgpuFxError, RuntimeError):
    """No OpenCL platform or device could be found or selected."""


class BuildError(GpgpuFxError, RuntimeError):
    """An OpenCL program failed to build; the message carries the build log."""


class Interrupted(KeyboardInterrupt):
    """A run stopped by SIGINT, SIGTERM or SIGHUP (a KeyboardInterrupt, so code that
    lets Ctrl-C through lets these through too)."""

    def __init__(self, signum: int = _signal.SIGINT):
        super().__init__(signum)
        self.signum = int(signum)

    @property
    def exit_code(self) -> int:
        return 128 + self.signum

    def __str__(self) -> str:
        try:
            name = _signal.Signals(self.signum).name
        except ValueError:
            name = f"signal {self.signum}"
        return f"interrupted ({name})"
