"""FastNoise Lite (through ``pyfastnoiselite``) as the noise benchmarks' peer, on one thread
or split over worker processes.

``pyfastnoiselite``'s ``gen_from_coords`` holds the GIL, so threads in one process do not
run it in parallel; its best use of several cores is one process per core, each filling a
share of the output in shared memory (workers started once, coordinates shared once, so a
timed call pays only the split and the wait). The benchmark times both and reports the
faster, with the number of cores it used.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from multiprocessing import shared_memory
from typing import Any

import numpy as np

_WORKER: dict[str, Any] = {}


def _settings(mod, gen, settings: dict[str, Any]) -> None:
    for key, value in settings.items():
        if isinstance(value, str):  # an enum member by name, e.g. NoiseType_OpenSimplex2
            enum = {"noise_type": mod.NoiseType, "fractal_type": mod.FractalType,
                    "cellular_distance_function": mod.CellularDistanceFunction,
                    "cellular_return_type": mod.CellularReturnType,
                    "domain_warp_type": mod.DomainWarpType}[key]
            value = getattr(enum, value)
        setattr(gen, key, value)


def make(settings: dict[str, Any]):
    """A FastNoiseLite object with ``settings`` (attribute -> value or enum member name)."""
    import pyfastnoiselite.pyfastnoiselite as mod

    gen = mod.FastNoiseLite(int(settings.get("seed", 0)))
    _settings(mod, gen, {k: v for k, v in settings.items() if k != "seed"})
    return gen


def _work(task) -> None:
    cname, oname, n, a, b, settings = task
    shms = _WORKER.setdefault("shm", {})
    for name in (cname, oname):
        if name not in shms:
            shms[name] = shared_memory.SharedMemory(name=name)
    coords = np.ndarray((2, n), np.float32, buffer=shms[cname].buf)
    out = np.ndarray((n,), np.float32, buffer=shms[oname].buf)
    out[a:b] = make(settings).gen_from_coords(coords[:, a:b])


class Peer:
    """FastNoise Lite over fixed 2D coordinates, on ``procs`` processes (1: this one)."""

    def __init__(self, coords: np.ndarray, procs: int = 1):
        self.coords = np.ascontiguousarray(coords, np.float32)
        self.n = self.coords.shape[1]
        self.procs = max(1, int(procs))
        self._pool = None
        if self.procs > 1:
            self._cshm = shared_memory.SharedMemory(create=True, size=self.coords.nbytes)
            self._oshm = shared_memory.SharedMemory(create=True, size=4 * self.n)
            np.ndarray(self.coords.shape, np.float32, buffer=self._cshm.buf)[:] = self.coords
            # spawn: the parent holds OpenCL threads, which fork would copy half-alive
            self._pool = mp.get_context("spawn").Pool(self.procs)
            self._pool.map(_work, self._tasks({"noise_type": "NoiseType_Value"}))  # warm up

    def _tasks(self, settings):
        cuts = np.linspace(0, self.n, self.procs + 1).astype(int)
        return [(self._cshm.name, self._oshm.name, self.n, int(a), int(b), settings)
                for a, b in zip(cuts[:-1], cuts[1:])]

    def generator(self, settings: dict[str, Any]):
        """A callable that renders ``settings`` over the coordinates (numpy float32 out)."""
        if self._pool is None:
            gen = make(settings)
            return lambda: gen.gen_from_coords(self.coords)
        tasks = self._tasks(settings)

        def run() -> np.ndarray:
            self._pool.map(_work, tasks)
            return np.ndarray((self.n,), np.float32, buffer=self._oshm.buf)

        return run

    def close(self) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None
            for shm in (self._cshm, self._oshm):
                shm.close()
                shm.unlink()


def available() -> bool:
    try:
        import pyfastnoiselite.pyfastnoiselite  # noqa: F401
    except Exception:  # noqa: BLE001 - a broken optional peer is just absent
        return False
    return True


def cores() -> int:
    return os.cpu_count() or 1
