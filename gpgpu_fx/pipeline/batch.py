"""Batch runs of a pipeline over frame sequences: threaded on one machine, or on Dask.

Frame syntax is oiiotool's (:mod:`.frames`): ``shot.#.exr`` (``#`` is four digits),
``shot.@@@@.exr`` (``@`` one digit), ``shot.%04d.exr``, and frame sets ``1-100``,
``1-100x2`` (every second), ``1,5,10-20``.

On one machine (:func:`run_local`) frames are in flight as in Intel's three-instance
MLAA pipeline: reader threads decode the next frames while the device computes one and
writer threads encode the previous ones (OpenImageIO releases the GIL while it
decompresses). The device runs one frame at a time in its in-order queue; the pool
hands the buffers of frame N to frame N+1 as soon as N's kernels are enqueued.

On Dask (:func:`run_dask`) each task is one whole frame; each worker process builds its
OpenCL context and programs once and keeps them (module globals), and PoCL is limited
to that worker's share of the cores (``POCL_CPU_MAX_CU_COUNT``, and
``POCL_MAX_PTHREAD_COUNT`` that PoCL 3.0 reads) so workers do not
oversubscribe the machine.

Every output is written to a temporary name of this process, checked, and renamed
(:func:`gpgpu_fx.io.write_image`), so a killed batch leaves no partial output and a
failed write (a full disk) fails its frame; ``resume`` skips frames whose outputs exist
and read back whole. A bad frame is reported and the others go on. Two batches may share
an output folder: each removes only its own temporaries (and those of dead processes),
and where both write a frame the later rename wins. An interrupt (Ctrl-C, SIGTERM)
cancels the frames not started and stops without waiting for the ones in flight.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from collections import deque
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from ..errors import GpgpuFxError, UsageError
from . import frames as F
from .graph import Pipeline
from .schedule import Plan, RunStats, execute, finish_frame, output_files, outputs_valid, read_inputs

POCL_ENV = "POCL_CPU_MAX_CU_COUNT"
# PoCL 3.0's pthread driver (the PyPI build here) still reads the older name; later
# releases read POCL_CPU_MAX_CU_COUNT. Measured: only this one changes the CU count here.
POCL_ENV_OLD = "POCL_MAX_PTHREAD_COUNT"


def pocl_env(cores: int) -> dict[str, str]:
    """Environment that limits PoCL's CPU device to ``cores`` threads (both names)."""
    return {POCL_ENV: str(int(cores)), POCL_ENV_OLD: str(int(cores))}


# -- frame sequences --------------------------------------------------------------------

@dataclass
class FrameTask:
    """One frame of a batch: its input files and its main output path."""

    frame: int
    inputs: list[str]
    output: str


parse_frames = F.parse_frames
frame_path = F.frame_path


def expand(in_patterns: Sequence[str], out_pattern: str, frames: str | None = None) -> list[FrameTask]:
    """The frames of a batch: ``frames`` (a frame set) or, when None, those of the first
    input pattern found on disk."""
    if not in_patterns:
        raise UsageError("batch needs at least one input pattern")
    ins = [F.pattern(p) for p in in_patterns]  # each parsed once: checked here, used per frame
    out = F.pattern(out_pattern, "output pattern")
    nums = parse_frames(frames) if frames else ins[0].on_disk()
    if not nums:
        raise UsageError(f"no frames: none given with --frames and no file matches {in_patterns[0]!r}")
    return [FrameTask(f, [q.path(f) for q in ins], out.path(f)) for f in nums]


# -- results ----------------------------------------------------------------------------

@dataclass
class FrameResult:
    """What happened to one frame: ``done``, ``skipped`` (resume) or ``failed``."""

    frame: int
    status: str
    error: str | None = None
    read_ms: float = 0.0
    compute_ms: float = 0.0
    write_ms: float = 0.0
    outputs: list[str] = field(default_factory=list)
    stats: RunStats | None = None
    worker: str | None = None


@dataclass
class BatchSummary:
    results: list[FrameResult]
    wall_s: float
    peak_bytes: int = 0

    @property
    def failed(self) -> list[FrameResult]:
        return [r for r in self.results if r.status == "failed"]

    def count(self, status: str) -> int:
        return sum(r.status == status for r in self.results)

    @property
    def exit_code(self) -> int:
        return 1 if self.failed else 0

    def format(self) -> str:
        done = self.count("done")
        rate = done / self.wall_s if self.wall_s > 0 else 0.0
        lines = [f"{done} frame(s) written, {self.count('skipped')} skipped (already done), "
                 f"{len(self.failed)} failed, in {self.wall_s:.2f} s ({rate:.2f} frames/s)"]
        ok = [r for r in self.results if r.status == "done"]
        if ok:
            n = len(ok)
            lines.append(f"per frame: read {sum(r.read_ms for r in ok) / n:.1f} ms, device "
                         f"{sum(r.compute_ms for r in ok) / n:.1f} ms, write {sum(r.write_ms for r in ok) / n:.1f} ms"
                         + (f"; peak device memory {self.peak_bytes / 2**20:.2f} MiB" if self.peak_bytes else ""))
        for r in self.failed:
            lines.append(f"frame {r.frame} failed: {r.error}")
        return "\n".join(lines)


def _error_text(exc: BaseException) -> str:
    if isinstance(exc, GpgpuFxError):
        return str(exc).strip().splitlines()[0]
    return f"{type(exc).__name__}: {exc}"


def clean_temps(plan: Plan, out_path: str) -> None:
    """Remove temporary files a killed run (a dead process on this host) left for this
    frame's outputs; a live run's temporaries are left alone."""
    from ..io import clean_stale_temps

    for path in output_files(plan, out_path):
        clean_stale_temps(path)


def _prepare_frame(plan: Plan, task: FrameTask, resume: bool):
    """Reader stage: None when resume finds the frame done, else its host inputs."""
    if resume and outputs_valid(plan, task.output):
        return None
    clean_temps(plan, task.output)
    return read_inputs(plan, task.inputs)


def _complete(plan: Plan, task: FrameTask, pend, host) -> FrameResult:
    """Writer stage: wait for the frame's downloads and write its files."""
    res = finish_frame(plan, pend, host, task.output)
    return FrameResult(task.frame, "done", None, host.read_ms, res.stats.device_ms, res.stats.write_ms,
                       list(output_files(plan, task.output)), res.stats)


def _skipped(plan: Plan, task: FrameTask) -> FrameResult:
    return FrameResult(task.frame, "skipped", outputs=list(output_files(plan, task.output)))


# -- one machine ------------------------------------------------------------------------

def run_local(pipeline: Pipeline, tasks: Sequence[FrameTask], resume: bool = False, in_flight: int = 4,
              readers: int = 2, writers: int = 3, on_frame: Callable[[FrameResult], None] | None = None,
              device=None, outputs: Sequence[str] | None = None) -> BatchSummary:
    """Run ``tasks`` with reading, device compute and writing overlapped.

    Parameters
    ----------
    in_flight
        Frames read ahead of the device and, separately, frames waiting for their
        writer (the seed's pipeline keeps three in flight).
    readers, writers
        I/O threads; more writers than readers because compressing an EXR costs about
        twice as much as decoding it.
    on_frame
        Called with each :class:`FrameResult` as it completes (any thread).
    """
    from ..runtime import get_device

    plan = pipeline.plan(outputs)
    dev = device or get_device()
    dev.pool.reset_peak()
    base = dev.pool.in_use
    in_flight = max(1, int(in_flight))
    results: list[FrameResult] = []
    lock = threading.Lock()

    def report(r: FrameResult) -> FrameResult:
        with lock:
            results.append(r)
        if on_frame is not None:
            on_frame(r)
        return r

    def finish(task: FrameTask, pend, host) -> FrameResult:
        try:
            return report(_complete(plan, task, pend, host))
        except Exception as exc:  # noqa: BLE001 - a frame's failure is reported, the batch goes on
            return report(FrameResult(task.frame, "failed", _error_text(exc)))

    t0 = time.perf_counter()
    todo = iter(tasks)
    reads: deque = deque()
    writes: set = set()
    rpool = ThreadPoolExecutor(max(1, readers), thread_name_prefix="gfx-read")
    wpool = ThreadPoolExecutor(max(1, writers), thread_name_prefix="gfx-write")
    try:
        def refill() -> None:
            while len(reads) < in_flight:
                t = next(todo, None)
                if t is None:
                    return
                reads.append((t, rpool.submit(_prepare_frame, plan, t, resume)))

        refill()
        while reads:
            task, fut = reads.popleft()
            refill()
            try:
                host = fut.result()
            except Exception as exc:  # noqa: BLE001
                report(FrameResult(task.frame, "failed", _error_text(exc)))
                continue
            if host is None:
                report(_skipped(plan, task))
                continue
            while len(writes) >= in_flight:
                _, writes = wait(writes, return_when=FIRST_COMPLETED)
            try:
                pend = execute(plan, host.images, device=dev, reset_peak=False)
            except Exception as exc:  # noqa: BLE001
                report(FrameResult(task.frame, "failed", _error_text(exc)))
                continue
            writes.add(wpool.submit(finish, task, pend, host))
        wait(writes)
    except BaseException:
        # an interrupt: frames not started are cancelled, those in flight are not waited for
        rpool.shutdown(wait=False, cancel_futures=True)
        wpool.shutdown(wait=False, cancel_futures=True)
        raise
    rpool.shutdown()
    wpool.shutdown()
    results.sort(key=lambda r: r.frame)
    return BatchSummary(results, time.perf_counter() - t0, dev.pool.peak - base)


def run_naive(pipeline: Pipeline, tasks: Sequence[FrameTask], device=None) -> BatchSummary:
    """Read, compute, write one frame at a time (the baseline the benchmark compares to)."""
    from .schedule import run_frame

    plan = pipeline.plan()
    t0 = time.perf_counter()
    results = []
    for t in tasks:
        try:
            res = run_frame(plan, t.inputs, t.output, device=device)
            results.append(FrameResult(t.frame, "done", None, res.stats.read_ms, res.stats.device_ms,
                                       res.stats.write_ms, list(output_files(plan, t.output))))
        except Exception as exc:  # noqa: BLE001
            results.append(FrameResult(t.frame, "failed", _error_text(exc)))
    return BatchSummary(results, time.perf_counter() - t0)


# -- Dask -------------------------------------------------------------------------------

_WORKER_PLANS: dict[str, Plan] = {}


def _worker_setup(cores: int) -> str:
    """Limit this worker process's PoCL and OpenImageIO threads (before its device
    exists; PoCL reads the variable when the platform first loads). Ctrl-C is the
    client's to handle: a worker ignores SIGINT (the terminal sends it to every process
    of the group) and is shut down by the client."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the worker's main thread
        pass
    _quiet_stderr()
    for k, v in pocl_env(cores).items():
        os.environ.setdefault(k, v)
    try:
        import OpenImageIO as oiio

        oiio.attribute("threads", int(os.environ[POCL_ENV]))
        oiio.attribute("exr_threads", int(os.environ[POCL_ENV]))
    except Exception:  # noqa: BLE001 - an old OIIO without the attribute just uses its default
        pass
    return os.environ[POCL_ENV]


def _dask_frame(pdict: dict, task: FrameTask, resume: bool, cores: int) -> FrameResult:
    """One frame on a Dask worker (errors become a failed FrameResult, not a task error)."""
    _worker_setup(cores)
    from ..runtime import get_device

    key = json.dumps(pdict, sort_keys=True, default=str)
    plan = _WORKER_PLANS.get(key)
    worker = f"{os.getpid()}"
    try:
        if plan is None:
            plan = Pipeline.from_dict(pdict).plan()
            _WORKER_PLANS[key] = plan
        host = _prepare_frame(plan, task, resume)
        if host is None:
            r = _skipped(plan, task)
        else:
            dev = get_device()  # one context per worker process, built once
            r = _complete(plan, task, execute(plan, host.images, device=dev), host)
    except Exception as exc:  # noqa: BLE001
        r = FrameResult(task.frame, "failed", _error_text(exc))
    r.worker = worker
    return r


_QUIETED = False


def _quiet_stderr() -> None:
    """Point a local worker's stderr at /dev/null (once): what a worker has to say comes
    back in its FrameResult, and a compiler or Dask message from a worker being shut down
    must not reach the user's terminal. ``GPGPU_FX_DEBUG=1`` keeps it."""
    global _QUIETED
    if _QUIETED or os.environ.get("GPGPU_FX_DEBUG") or not os.environ.get("GPGPU_FX_LOCAL_WORKER"):
        return
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, 2)
        os.close(fd)
        _QUIETED = True
    except OSError:
        pass


def _cores_per_worker(client) -> dict[str, int]:
    """Each worker's share of its host's cores (workers on one host split them)."""
    counts = client.run(os.cpu_count)
    hosts: dict[str, int] = {}
    for addr in counts:
        host = addr.rsplit(":", 1)[0]
        hosts[host] = hosts.get(host, 0) + 1
    return {a: max(1, (n or 1) // hosts[a.rsplit(":", 1)[0]]) for a, n in counts.items()}


def run_dask(pipeline: Pipeline, tasks: Sequence[FrameTask], scheduler: str = "dask", workers: int | None = None,
             resume: bool = False, on_frame: Callable[[FrameResult], None] | None = None) -> BatchSummary:
    """Run ``tasks`` on Dask: ``scheduler="dask"`` starts a local cluster of ``workers``
    processes (default: one per core, one thread each); ``"tcp://HOST:PORT"`` uses a
    running scheduler (the workers need gpgpu_fx installed)."""
    import logging

    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise UsageError("--scheduler dask needs dask.distributed: pip install 'dask[distributed]'") from None
    pipeline.plan()  # validate here, not once per worker
    pdict = pipeline.to_dict()
    cluster = None
    t0 = time.perf_counter()
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise UsageError(f"--workers must be at least 1, got {workers}")
    if scheduler == "dask":
        n = max(1, int(workers or os.cpu_count() or 1))
        cores = max(1, (os.cpu_count() or 1) // n)
        # the worker processes start with SIGINT ignored (it is inherited across exec), so
        # Ctrl-C in a terminal reaches only this process, which shuts them down quietly
        old = _ignore_sigint()
        try:
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.CRITICAL,
                                   env={**pocl_env(cores), "GPGPU_FX_LOCAL_WORKER": "1"})
        finally:
            _restore_sigint(old)
        client = Client(cluster)
        share = {a: cores for a in client.scheduler_info()["workers"]}
    elif scheduler.startswith(("tcp://", "tls://", "ws://", "inproc://")):
        try:
            client = Client(scheduler, timeout=30)
        except OSError as exc:
            raise UsageError(f"cannot reach Dask scheduler {scheduler}: {exc}") from None
        share = _cores_per_worker(client)
    else:
        raise UsageError(f"--scheduler must be local, dask or tcp://HOST:PORT, got {scheduler!r}")
    results: list[FrameResult] = []
    try:
        for addr, c in share.items():
            client.run(_worker_setup, c, workers=[addr])
        default = min(share.values()) if share else 1
        futs = [client.submit(_dask_frame, pdict, t, resume, default, pure=False) for t in tasks]
        for fut in as_completed(futs):
            r = fut.result()
            results.append(r)
            if on_frame is not None:
                on_frame(r)
    finally:
        _quiet_close(client, cluster)
    results.sort(key=lambda r: r.frame)
    peak = max((r.stats.peak_bytes for r in results if r.stats), default=0)
    return BatchSummary(results, time.perf_counter() - t0, peak)


def _ignore_sigint():
    try:
        return signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        return None


def _restore_sigint(old) -> None:
    if old is not None:
        signal.signal(signal.SIGINT, old)


def _quiet_close(client, cluster) -> None:
    """Close the client and a local cluster without their shutdown chatter (an
    interrupted batch prints one line, not the workers' logs)."""
    import logging

    quiet = [logging.getLogger(n) for n in ("distributed", "tornado", "asyncio")]
    levels = [q.level for q in quiet]
    for q in quiet:
        q.setLevel(logging.CRITICAL)
    old = _ignore_sigint()
    try:
        try:
            client.close()
        except Exception:  # noqa: BLE001 - closing must not hide the batch's result
            pass
        if cluster is not None:
            try:
                cluster.close()
            except Exception:  # noqa: BLE001
                pass
    finally:
        _restore_sigint(old)
        for q, lv in zip(quiet, levels):
            q.setLevel(lv)
