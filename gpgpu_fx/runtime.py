"""OpenCL runtime: device choice, one context and in-order queue, program build cache.

Device choice, first match wins:

1. an explicit ``spec`` passed to :func:`get_device` / :func:`set_default_device`
   (the CLI's ``--device`` flag);
2. the ``GPGPU_FX_DEVICE`` environment variable;
3. the first PoCL CPU device, else the first device of the first platform.

A spec is an index into the flat list printed by ``gpgpu-fx devices`` or a
case-insensitive substring of "platform name / device name".

Programs are built lazily, once per process and device (never at import). PoCL keeps its
own on-disk cache of compiled kernels (``POCL_CACHE_DIR``), which makes a warm build cost
tens of milliseconds. Kernel sources come from the installed ``gpgpu_fx.clkernels``
package; ``#include "x.h"`` finds the shared headers there. Builds are quiet: the kernels
compile without warnings; they are built with ``-w`` unless ``GPGPU_FX_DEBUG=1``, which shows
every build's log instead.
"""

from __future__ import annotations

import os
import sys
import threading
import time
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

from ._paths import package_dir
from .errors import BuildError, NoDeviceError

try:  # imported lazily by callers via this module only
    import pyopencl as cl
except ImportError as exc:  # pragma: no cover - pyopencl is a hard dependency
    raise NoDeviceError(
        "pyopencl is not installed; install gpgpu-fx with `pip install gpgpu-fx` "
        "(it brings pyopencl and PoCL)"
    ) from exc

ENV_VAR = "GPGPU_FX_DEVICE"
DEBUG_VAR = "GPGPU_FX_DEBUG"
NO_DEVICE_HINT = (
    "no OpenCL device found; `pip install pocl-binary-distribution` gives a CPU device, "
    "or install your GPU vendor's OpenCL driver (ICD)"
)


def debug_enabled() -> bool:
    """Whether ``GPGPU_FX_DEBUG`` asks for build logs and tracebacks (set and not 0)."""
    return os.environ.get(DEBUG_VAR, "") not in ("", "0")


def kernel_dir() -> Path:
    """Folder holding the OpenCL sources (``*.cl``) and shared headers (``*.h``)."""
    return package_dir("gpgpu_fx.clkernels")


@dataclass(frozen=True)
class DeviceInfo:
    """One entry of the flat device list."""

    index: int
    platform: str
    name: str
    type: str
    compute_units: int
    global_mem: int
    fp64: bool

    @property
    def label(self) -> str:
        return f"{self.platform} / {self.name}"


def _all_devices() -> list[tuple[DeviceInfo, "cl.Device"]]:
    try:
        platforms = cl.get_platforms()
    except cl.Error:  # PLATFORM_NOT_FOUND_KHR when no ICD is installed
        platforms = []
    out = []
    for plat in platforms:
        try:
            devs = plat.get_devices()
        except cl.Error:
            continue
        for d in devs:
            info = DeviceInfo(
                index=len(out),
                platform=plat.name.strip(),
                name=d.name.strip(),
                type=cl.device_type.to_string(d.type),
                compute_units=d.max_compute_units,
                global_mem=d.global_mem_size,
                fp64=bool(d.double_fp_config),
            )
            out.append((info, d))
    return out


def list_devices() -> list[DeviceInfo]:
    """All OpenCL devices on all platforms, in the order device indices refer to."""
    return [info for info, _ in _all_devices()]


def _pick(spec: str | int | None) -> tuple[DeviceInfo, "cl.Device"]:
    devices = _all_devices()
    if not devices:
        raise NoDeviceError(NO_DEVICE_HINT)
    if spec is None or spec == "":
        for info, d in devices:
            if "portable computing language" in info.platform.lower() or "pocl" in info.platform.lower():
                if d.type & cl.device_type.CPU:
                    return info, d
        return devices[0]
    text = str(spec).strip()
    if text.isdigit():
        i = int(text)
        if i >= len(devices):
            raise NoDeviceError(
                f"device index {i} out of range: {len(devices)} device(s); see `gpgpu-fx devices`"
            )
        return devices[i]
    for info, d in devices:
        if text.lower() in info.label.lower():
            return info, d
    names = "; ".join(f"{i.index}: {i.label}" for i, _ in devices)
    raise NoDeviceError(f"no OpenCL device matches {text!r}; devices are: {names}")


def default_index() -> int | None:
    """Index of the device a plain call would use, or None when there is none."""
    try:
        return _pick(os.environ.get(ENV_VAR))[0].index
    except NoDeviceError:
        return None


# work units (the caller's estimate, e.g. pixels x points tested) one slice of
# Device.launch_sliced holds: a fraction of a second on a CPU device
SLICE_WORK = 2**26


@dataclass
class _Pool:
    """Free buffers by byte size, so chained effects reuse memory instead of allocating."""

    free: dict[int, list] = field(default_factory=dict)
    in_use: int = 0
    peak: int = 0
    allocations: int = 0

    def reset_peak(self) -> None:
        self.peak = self.in_use


class Device:
    """An OpenCL context with one in-order, profiling-enabled queue and a program cache.

    Parameters
    ----------
    spec
        Index or name substring (see module docs); ``None`` picks the default device.
    """

    def __init__(self, spec: str | int | None = None):
        self.info, self.cl_device = _pick(spec)
        self.context = cl.Context([self.cl_device])
        self.queue = cl.CommandQueue(
            self.context, properties=cl.command_queue_properties.PROFILING_ENABLE
        )
        self.is_cpu = bool(self.cl_device.type & cl.device_type.CPU)
        plat = self.info.platform.lower()
        self.is_pocl = "portable computing language" in plat or "pocl" in plat
        self._programs: dict[tuple[str, str], "cl.Program"] = {}
        self._kernels: dict[tuple[str, str, str], "cl.Kernel"] = {}
        self._lock = threading.RLock()
        self.pool = _Pool()
        self._recorders: list[list] = []
        self._held: list[tuple] = []  # (marker event, objects queued commands may read)
        self.build_count = 0

    def __repr__(self) -> str:
        return f"Device({self.info.label!r})"

    # -- programs ---------------------------------------------------------------------
    def program(self, filename: str, options: str = "") -> "cl.Program":
        """Build ``clkernels/filename`` once for this device and return it."""
        key = (filename, options)
        with self._lock:
            prog = self._programs.get(key)
            if prog is not None:
                return prog
            path = kernel_dir() / filename
            try:
                src = path.read_text()
            except OSError as exc:
                raise BuildError(f"kernel source {filename} not found in {kernel_dir()}") from exc
            opts = [f"-I{kernel_dir()}"] + options.split()
            if self.is_pocl:
                opts.append("-DGFX_POCL")
            if not debug_enabled():
                # the kernels build clean here; -w keeps another compiler's diagnostics
                # (PoCL's clang prints "N warnings generated." itself) off a user's terminal
                opts.append("-w")
            prog = cl.Program(self.context, src)
            try:
                with warnings.catch_warnings():
                    # the log is shown below, under GPGPU_FX_DEBUG, not as a Python warning
                    warnings.simplefilter("ignore", cl.CompilerWarning)
                    prog.build(options=[o for o in opts if o])
            except cl.RuntimeError as exc:
                raise BuildError(
                    f"OpenCL build of {filename} failed on {self.info.label}:\n{self._log(prog)}"
                ) from exc
            if debug_enabled():
                log = self._log(prog)
                print(f"gpgpu_fx: built {filename} {options}".rstrip()
                      + (f":\n{log}" if log else " (empty log)"), file=sys.stderr)
            self.build_count += 1
            self._programs[key] = prog
            return prog

    def _log(self, prog: "cl.Program") -> str:
        return (prog.get_build_info(self.cl_device, cl.program_build_info.LOG) or "").strip()

    def kernel(self, filename: str, name: str, options: str = "") -> "cl.Kernel":
        """A kernel object from a program, created once and reused."""
        key = (filename, name, options)
        with self._lock:
            k = self._kernels.get(key)
            if k is None:
                k = getattr(self.program(filename, options), name)
                self._kernels[key] = k
            return k

    # -- launching --------------------------------------------------------------------
    def launch(
        self,
        kernel: "cl.Kernel",
        global_size: Sequence[int],
        local_size: Sequence[int] | None,
        *args,
        wait_for=None,
        label: str | None = None,
        global_offset: Sequence[int] | None = None,
    ) -> "cl.Event":
        """Enqueue ``kernel``, padding ``global_size`` up to a multiple of ``local_size``.

        Kernels guard against the padded work-items with the true sizes they get as
        arguments. The event is recorded by any active :meth:`record` block.
        ``global_offset``: the first work-item's global id (a slice of a launch).
        """
        if local_size is not None:
            global_size = tuple(
                -(-int(g) // int(l)) * int(l) for g, l in zip(global_size, local_size)
            )
            local_size = tuple(int(l) for l in local_size)
        else:
            global_size = tuple(int(g) for g in global_size)
        with self._lock:
            kernel.set_args(*args)
            evt = cl.enqueue_nd_range_kernel(
                self.queue, kernel, global_size, local_size, wait_for=wait_for,
                global_work_offset=global_offset,
            )
            if self._held:
                self._reap()
        for rec in self._recorders:
            rec.append((label or kernel.function_name, evt))
        return evt

    def launch_sliced(
        self,
        kernel: "cl.Kernel",
        global_size: Sequence[int],
        local_size: Sequence[int] | None,
        *args,
        work: float,
        label: str | None = None,
    ) -> list:
        """:meth:`launch` split into slices along the last axis of ``global_size``.

        ``work`` is the caller's estimate of the launch's cost (for example pixels times
        points tested); a launch of at most :data:`SLICE_WORK` is one plain launch. A
        longer one is enqueued slice by slice with global offsets (the kernel must use
        ``get_global_id`` and guard with its true sizes, as every kernel here does),
        each after the one before has finished, so one is queued at a time: Ctrl-C or a
        signal stops it within a slice instead of after the whole launch. A slice is at
        least one local size of rows, which bounds how fine this can go. Returns the
        slices' events.
        """
        gs = [int(g) for g in global_size]
        ls = [int(l) for l in local_size] if local_size is not None else [1] * len(gs)
        steps = -(-gs[-1] // ls[-1])  # local-size steps along the sliced axis
        n = min(steps, max(1, int(-(-float(work) // SLICE_WORK))))
        if n <= 1:
            return [self.launch(kernel, global_size, local_size, *args, label=label)]
        per = -(-steps // n) * ls[-1]
        events: list = []
        for start in range(0, gs[-1], per):
            if events:
                self.wait(events[-1])
            size = [*gs[:-1], min(per, gs[-1] - start)]
            offset = [0] * (len(gs) - 1) + [start]
            events.append(self.launch(kernel, size, local_size, *args, label=label,
                                      global_offset=offset))
        return events

    def wait(self, event: "cl.Event") -> None:
        """Wait for ``event``. In the main thread it waits in short sleeps, so signal
        handlers run meanwhile (Ctrl-C, SIGTERM are honoured while a kernel runs)."""
        if threading.current_thread() is not threading.main_thread():
            event.wait()
            return
        self.queue.flush()
        delay = 2e-5
        while event.command_execution_status > 0:  # CL_COMPLETE is 0, errors are negative
            time.sleep(delay)
            delay = min(delay * 2, 0.002)
        event.wait()  # raises for a failed command

    @contextmanager
    def record(self) -> Iterator[list]:
        """Collect ``(label, event)`` for every kernel launched inside the block."""
        rec: list = []
        self._recorders.append(rec)
        try:
            yield rec
        finally:
            # by identity: two recorders holding equal event lists compare equal
            self._recorders[:] = [r for r in self._recorders if r is not rec]

    def finish(self) -> None:
        self.queue.finish()
        with self._lock:
            self._held.clear()

    def hold_until_done(self, obj) -> None:
        """Keep ``obj`` (a buffer, host memory) alive until every command enqueued so far
        has run: a dropped image's memory must outlive the kernels that read it."""
        with self._lock:
            try:
                self._held.append((cl.enqueue_marker(self.queue), obj))
            except cl.Error:  # the queue is gone (interpreter shutdown): nothing is pending
                return
            self._reap()

    def _reap(self) -> None:
        done = cl.command_execution_status.COMPLETE
        self._held = [(e, o) for e, o in self._held if e.command_execution_status != done]

    # -- memory -----------------------------------------------------------------------
    def alloc(self, nbytes: int) -> "cl.Buffer":
        """A device buffer of at least ``nbytes`` from the pool (contents undefined)."""
        nbytes = max(int(nbytes), 1)
        with self._lock:
            bucket = self.pool.free.get(nbytes)
            if bucket:
                buf = bucket.pop()
            else:
                buf = cl.Buffer(self.context, cl.mem_flags.READ_WRITE, nbytes)
                self.pool.allocations += 1
            self.pool.in_use += nbytes
            self.pool.peak = max(self.pool.peak, self.pool.in_use)
            return buf

    def release(self, buf: "cl.Buffer", nbytes: int) -> None:
        """Give a pooled buffer back; later allocations of the same size reuse it."""
        with self._lock:
            self.pool.in_use -= max(int(nbytes), 1)
            self.pool.free.setdefault(max(int(nbytes), 1), []).append(buf)

    def disown(self, nbytes: int) -> None:
        """A pooled buffer of ``nbytes`` leaves the pool for good (it is freed when its
        last holder, e.g. a ``pyopencl.array.Array``, goes)."""
        with self._lock:
            self.pool.in_use -= max(int(nbytes), 1)

    def fill_zero(self, buf: "cl.Buffer", nbytes: int) -> "cl.Event":
        return cl.enqueue_fill_buffer(self.queue, buf, np.uint8(0), 0, int(nbytes))


_default: Device | None = None
_default_lock = threading.Lock()


def get_device(spec: str | int | None = None) -> Device:
    """The process-wide default :class:`Device`, created on first use.

    With ``spec`` given, a new Device for it is returned (not the default).
    """
    global _default
    if spec is not None:
        return Device(spec)
    with _default_lock:
        if _default is None:
            _default = Device(os.environ.get(ENV_VAR))
        return _default


def set_default_device(spec: str | int | Device | None) -> Device:
    """Make ``spec`` (or a ready Device) the process-wide default and return it."""
    global _default
    dev = spec if isinstance(spec, Device) else Device(spec)
    with _default_lock:
        _default = dev
    return dev


def event_ms(evt: "cl.Event") -> float:
    """Device time of a finished profiling event, in milliseconds."""
    evt.wait()
    return (evt.profile.end - evt.profile.start) * 1e-6


def events_ms(events: Sequence) -> float:
    """Sum of device times of ``events`` (``cl.Event`` or ``(label, event)`` pairs)."""
    total = 0.0
    for e in events:
        total += event_ms(e[1] if isinstance(e, tuple) else e)
    return total


def chunk_grid(n: int, device: Device, chunk: int = 8192) -> tuple[tuple[int], tuple[int], int]:
    """Global size, local size and chunk length for a kernel whose work-items each walk
    ``chunk`` consecutive elements of ``n``, the layout PoCL vectorises best
    (docs/pocl.md#chunks). GPUs get one element per work-item instead."""
    if not device.is_cpu:
        chunk = 1
        local = 64
    else:
        local = 4
        # keep at least ~8 work-groups per core for load balance on small images
        while chunk > 256 and -(-n // chunk) < 16 * local:
            chunk //= 2
    groups = max(1, -(-n // chunk))
    return (groups,), (local,), chunk
