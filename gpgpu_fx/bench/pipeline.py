"""Pipeline benchmark: the three bars of the scheduler, each a ratio measured in one run.

1. A 4-node chain on the device: wall time of a run against the sum of its kernel
   times (no hidden host round trips or recompiles). Inputs are already on the device;
   the run includes the final download. A second chain with SSAO shows what an effect
   that syncs with the host (SSAO fits the camera on the host) costs.
2. A batch of EXR frames (copies of the Blender G-buffer, each shifted, or synthetic
   frames when the shared data is absent): frames/s of the threaded batch (readers,
   device, writers overlapping) against the naive loop (read, compute, write one frame
   at a time, same pipeline), run in turns with the order flipped each turn; the ratio
   is the median over turns of naive wall / batch wall (adjacent runs share the load of
   a shared machine), best-of and the cores each used are reported beside it.
3. Peak device memory of the sample SSAO + composite + MLAA pipeline against the least
   it can need: for each step, the bytes of every value alive across it (produced
   earlier, consumed then or later) plus that step's own peak (its outputs and its
   internal scratch, measured by running it alone with its inputs resident); the bound
   is the largest of these sums.
"""

from __future__ import annotations

import os
import resource
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from .._paths import sample, shared_data
from ..image import DeviceImage
from ..io import read_image
from ..runtime import events_ms, get_device
from . import BenchContext, BenchRecord, register_bench

BLENDER = shared_data("blender", "shared_gbuffer.exr") or Path("shared_gbuffer.exr.absent")


def _sample(name: str):
    from ..pipeline import Pipeline

    return Pipeline.from_toml(sample("pipelines", name))


def _gbuffer(height: int, width: int) -> dict[str, np.ndarray]:
    """Beauty, position, normal, depth: the Blender G-buffer tiled to size, or synthetic."""
    if BLENDER.is_file():
        parts = {k: np.asarray(read_image(BLENDER, f"ViewLayer.{k}")) for k in ("Combined", "Position", "Normal", "Depth")}
        reps = (-(-height // 360), -(-width // 640))

        def tile(a):
            t = np.tile(a, reps + ((1,) if a.ndim == 3 else ()))
            return np.ascontiguousarray(t[:height, :width])

        return {"beauty": tile(parts["Combined"]), "position": tile(parts["Position"]),
                "normal": tile(parts["Normal"]), "depth": tile(parts["Depth"])}
    from ..pipeline.testdata import gbuffer

    g = gbuffer(height, width, 1)
    return {"beauty": np.ascontiguousarray(g[..., :4]), "position": np.ascontiguousarray(g[..., 4:7]),
            "normal": np.ascontiguousarray(g[..., 7:10]), "depth": np.ascontiguousarray(g[..., 10])}


def _chain_rows(ctx: BenchContext) -> list[BenchRecord]:
    from ..pipeline import Pipeline
    from ..pipeline.schedule import execute

    dev = get_device()
    w, h = (640, 360) if ctx.quick else (min(ctx.width, 1920), min(ctx.height, 1080))
    g = _gbuffer(h, w)
    ao_in = np.ascontiguousarray(np.clip(g["depth"] * 0, 0, 1) + 0.25, dtype=np.float32)
    plain = Pipeline("chain4")
    plain.input("beauty").input("ao")
    plain.node("lit", "composite_ao", color="beauty", ao="ao")
    plain.node("aa", "mlaa", image="lit")
    plain.node("gray", "grayscale", image="aa", keep_channels=True, method="rec709")
    plain.node("aa2", "mlaa", image="gray")
    plain.output("aa2")
    with_ssao = Pipeline("chain4_ssao")
    with_ssao.input("depth").input("beauty")
    with_ssao.node("pos", "position_from_depth", depth="depth", fov_y=22.9)
    with_ssao.node("nrm", "normals_from_position", position="pos")
    with_ssao.node("ao", "ssao", position="pos", normal="nrm", fov_y=22.9)
    with_ssao.node("lit", "composite_ao", color="beauty", ao="ao")
    with_ssao.output("lit")
    z = np.where(g["depth"] > 1e9, 0, g["depth"]).astype(np.float32)
    rows = []
    for pipe, host in ((plain, {"beauty": g["beauty"], "ao": ao_in}), (with_ssao, {"depth": z, "beauty": g["beauty"]})):
        inputs = {k: DeviceImage.from_numpy(v, dev, zero_copy=False) for k, v in host.items()}
        plan = pipe.plan()
        ratios, kern, walls = [], [], []
        for i in range(1 + max(3, ctx.repeat)):
            dev.finish()
            with dev.record() as rec:
                t0 = time.perf_counter()
                execute(plan, inputs, device=dev).wait()
                dev.finish()
                wall = (time.perf_counter() - t0) * 1e3
            k_ms = events_ms(rec)
            if i:  # the first run builds programs
                ratios.append(wall / k_ms)
                kern.append(k_ms)
                walls.append(wall)
        names = " -> ".join(s.node for s in plan.steps)
        rows.append(BenchRecord("pipeline", f"{pipe.name} {w}x{h} ({names})", statistics.median(kern),
                                statistics.median(walls), extra={
                                    "wall_over_kernels_median": round(statistics.median(ratios), 3),
                                    "wall_over_kernels_best": round(min(ratios), 3),
                                    "bar": "wall <= 1.1 x kernels"}))
    return rows


def _write_frames(folder: Path, n: int, quick: bool) -> str:
    """``n`` EXR frames in ``folder``; returns their frame pattern (oiiotool: # = 4 digits)."""
    if BLENDER.is_file() and not quick:
        from ..io import read_parts, write_parts

        parts = read_parts(BLENDER)
        for f in range(1, n + 1):
            write_parts(folder / f"g.{f:04d}.exr",
                        [type(p)(np.roll(np.asarray(p), 5 * f, axis=1), p.meta) for p in parts])
    else:
        from ..pipeline.testdata import write_frames

        write_frames(folder / "g.{}.exr", range(1, n + 1), *((90, 160) if quick else (360, 640)))
    return str(folder / "g.#.exr")


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _numpy_loop(pipe, tasks) -> None:
    """The naive loop as a script would write it: each effect called on numpy arrays
    (a host round trip per node), one frame at a time."""
    from ..pipeline.schedule import read_inputs, write_outputs

    plan = pipe.plan()
    dev = get_device()
    for t in tasks:
        host = read_inputs(plan, t.inputs)
        values = {(k, "image"): v for k, v in host.images.items()}
        for s in plan.steps:
            res = s.call(values, dev)
            values.update(zip(s.produces, res if len(s.produces) > 1 else (res,)))
        write_outputs(plan, {o: values[k] for o, k in plan.out_keys.items()}, host.metas, t.output)


def _batch_rows(ctx: BenchContext) -> list[BenchRecord]:
    from ..pipeline import batch as B

    n = 6 if ctx.quick else 16
    pipe = _sample("ssao_composite_mlaa.toml")
    runs = {
        "naive": lambda tasks: B.run_naive(pipe, tasks),
        "numpy": lambda tasks: _numpy_loop(pipe, tasks),
        "batch": lambda tasks: B.run_local(pipe, tasks),  # defaults: 4 in flight, 2 readers, 3 writers
    }
    walls: dict[str, list[float]] = {k: [] for k in runs}
    cpus: dict[str, list[float]] = {k: [] for k in runs}
    with tempfile.TemporaryDirectory(prefix="gfx-bench-") as td:
        td = Path(td)
        pattern = _write_frames(td, n, ctx.quick)
        B.run_naive(pipe, B.expand([pattern], str(td / "warm" / "o.#.exr"), "1"))  # build programs
        for rep in range(1 if ctx.quick else 5):  # interleaved, order flipped every rep:
            for name in (list(runs) if rep % 2 == 0 else list(runs)[::-1]):  # load hits all alike
                fn = runs[name]
                tasks = B.expand([pattern], str(td / f"{name}{rep}" / "o.#.exr"), f"1-{n}")
                c0, t0 = _cpu_s(), time.perf_counter()
                s = fn(tasks)
                walls[name].append(time.perf_counter() - t0)
                cpus[name].append(_cpu_s() - c0)
                assert s is None or s.exit_code == 0, s.format()
        same = all(np.array_equal(np.asarray(read_image(td / "naive0" / f"o.{f:04d}.exr")),
                                  np.asarray(read_image(td / "batch0" / f"o.{f:04d}.exr"))) for f in range(1, n + 1))
    src = "Blender G-buffer copies" if BLENDER.is_file() and not ctx.quick else "synthetic G-buffers"
    best = {k: min(v) for k, v in walls.items()}
    label = {"naive": "naive loop (pipeline, one frame at a time)", "numpy": "naive loop (effects on numpy)",
             "batch": "batch, frames in flight"}
    rows = []
    for name in runs:
        i = walls[name].index(best[name])
        extra = {"frames_per_s": round(n / best[name], 3), "walls_s": [round(w, 3) for w in walls[name]],
                 "cores_used": round(cpus[name][i] / best[name], 2), "cpu_s": round(cpus[name][i], 2)}
        if name == "batch":
            cores = os.cpu_count() or 1
            # the most any overlap can give: the batch's CPU work spread over every core
            bound = best["naive"] / (cpus[name][i] / cores)
            pairs = sorted(a / b for a, b in zip(walls["naive"], walls[name]))
            extra.update(throughput_vs_naive=round(statistics.median(pairs), 3),
                         throughput_vs_naive_pairs=[round(x, 3) for x in pairs],
                         throughput_vs_naive_best_of=round(best["naive"] / best[name], 3),
                         ideal_vs_naive_if_all_cores_busy=round(bound, 3),
                         throughput_vs_numpy_loop=round(statistics.median(
                             a / b for a, b in zip(walls["numpy"], walls[name])), 3),
                         bar=">= 1.5 x naive", outputs_identical=same)
        rows.append(BenchRecord("pipeline", f"{label[name]}, {n} EXR frames ({src})", None,
                                best[name] * 1e3 / n, baseline=name != "batch", extra=extra))
    return rows


def _memory_rows(ctx: BenchContext) -> list[BenchRecord]:
    from ..pipeline.schedule import execute

    dev = get_device()
    pipe = _sample("ssao_composite_mlaa.toml")
    plan = pipe.plan()
    if BLENDER.is_file():
        host = {k: np.asarray(read_image(BLENDER, pipe.inputs[k].channels)) for k in plan.inputs}
        src = "Blender G-buffer 640x360"
    else:
        g = _gbuffer(360, 640)
        host = {k: g[k] for k in plan.inputs}
        src = "synthetic 640x360"
    execute(plan, host, device=dev).wait()  # warm
    measured = execute(plan, host, device=dev).wait().stats.peak_bytes
    kept = execute(plan, host, device=dev, free=False).wait().stats.peak_bytes
    # the bound: run the steps by hand, each alone, and track what is alive across each
    dev.finish()
    values, size, born, last = {}, {}, {}, {}
    step_peak = []
    for i, s in enumerate(plan.steps):
        for name in s.uploads:
            key = (name, "image")
            values[key] = DeviceImage.from_numpy(host[name], dev, zero_copy=False)
            size[key], born[key] = values[key].nbytes, i
        for _, key in s.args:
            last[key] = i
        dev.finish()
        dev.pool.reset_peak()
        before = dev.pool.in_use
        res = s.call(values, dev)
        res = res if len(s.produces) > 1 else (res,)
        dev.finish()
        step_peak.append(dev.pool.peak - before)  # outputs + internal scratch of the step
        for key, img in zip(s.produces, res):
            values[key], size[key], born[key] = img, img.nbytes, i
            last.setdefault(key, i)
    needs = []
    for i, pk in enumerate(step_peak):
        alive = sum(size[k] for k in size if born[k] < i <= last[k]
                    or (born[k] == i and k[0] in plan.pipeline.inputs))
        needs.append(alive + pk)
    bound = max(needs)
    del values
    mb = 2 ** 20
    return [BenchRecord("pipeline", f"peak memory ssao+composite+mlaa ({src})", None, None, extra={
        "peak_MiB": round(measured / mb, 3), "needed_MiB": round(bound / mb, 3),
        "peak_over_needed": round(measured / bound, 3), "bar": "<= 1.5 x needed",
        "per_step_needed_MiB": {s.node: round(n / mb, 3) for s, n in zip(plan.steps, needs)},
        "peak_without_freeing_MiB": round(kept / mb, 3)})]


@register_bench("pipeline")
def bench_pipeline(ctx: BenchContext) -> list[BenchRecord]:
    rows = _chain_rows(ctx)
    rows += _memory_rows(ctx)
    rows += _batch_rows(ctx)
    return rows
