"""Batch of the Beachball sample pipeline: half output against float output, in one run.

    python benchmarks/io_half_batch.py [--frames N] [--repeat R]

Runs ``samples/pipelines/beachball_depth_ssao.toml`` over N frames of the OpenEXR
Beachball sequence (its two frames, repeated through links) with the threaded batch
runner, three ways timed in turn within every repeat (so a busy machine slows them
alike), best of R:

- ``float (inputs read as float32)``: the pipeline as it shipped before half support
  (``dtype = "float32"`` on its inputs, float32 files out: ``-d float``);
- ``half (the sample)``: the parts read and uploaded as half, float32 on the device,
  half files out;
- ``half in, -d float out``: the sample with float output, to separate the file type
  from the reading;
- ``half, --compression piz`` and ``half, --compression dwaa``: the sample with another
  compression than the source's zips.

Prints frames per second, the ratio to the float run, the bytes written per frame and
the mean read / device / write ms per frame. Needs ``../shared/data/openexr-images``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "openexr-images" / "Beachball"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    from gpgpu_fx import Pipeline
    from gpgpu_fx.pipeline import batch as B

    src = [DATA / "multipart.0001.exr", DATA / "multipart.0002.exr"]
    if not all(p.is_file() for p in src):
        raise SystemExit(f"Beachball frames not found in {DATA}")
    sample = ROOT / "samples" / "pipelines" / "beachball_depth_ssao.toml"
    variants = {}
    half = Pipeline.from_toml(sample)
    variants["half (the sample)"] = half
    flt = Pipeline.from_toml(sample)
    for d in flt.inputs.values():
        d.dtype = "float32"
    flt.set_write(dtype="float")
    variants["float (inputs read as float32)"] = flt
    hf = Pipeline.from_toml(sample)
    hf.set_write(dtype="float")
    variants["half in, -d float out"] = hf
    for comp in ("piz", "dwaa"):
        v = Pipeline.from_toml(sample)
        v.set_write(compression=comp)
        variants[f"half, --compression {comp}"] = v
    order = ["float (inputs read as float32)", "half (the sample)", "half in, -d float out",
             "half, --compression piz", "half, --compression dwaa"]
    with tempfile.TemporaryDirectory(prefix="gfx-halfbench-") as td:
        td = Path(td)
        for f in range(1, a.frames + 1):
            os.symlink(src[(f - 1) % 2], td / f"in.{f:04d}.exr")
        warm = B.expand([str(td / "in.#.exr")], str(td / "warm" / "o.#.exr"), "1-2")
        for name in order:
            B.run_local(variants[name], warm)  # programs built, caches warm
        best: dict[str, tuple] = {}
        for rep in range(a.repeat):
            for name in order:
                out = td / f"{order.index(name)}-{rep}"
                tasks = B.expand([str(td / "in.#.exr")], str(out / "o.#.exr"), f"1-{a.frames}")
                t0 = time.perf_counter()
                s = B.run_local(variants[name], tasks)
                wall = time.perf_counter() - t0
                assert s.exit_code == 0, s.format()
                nbytes = sum(p.stat().st_size for p in out.iterdir()) / a.frames
                ok = [r for r in s.results if r.status == "done"]
                per = tuple(sum(getattr(r, k) for r in ok) / len(ok) for k in ("read_ms", "compute_ms", "write_ms"))
                fps = a.frames / wall
                if name not in best or fps > best[name][0]:
                    best[name] = (fps, nbytes, per)
    base = best[order[0]][0]
    print(f"Beachball sample batch, {a.frames} frames of 877x876, best of {a.repeat} (interleaved)")
    for name in order:
        fps, nbytes, (r, c, w) = best[name]
        print(f"{name:32s} {fps:6.2f} frames/s  x{fps / base:4.2f}  {nbytes / 2**20:5.2f} MiB/frame  "
              f"read {r:5.1f} ms, device {c:5.1f} ms, write {w:5.1f} ms")


if __name__ == "__main__":
    main()
