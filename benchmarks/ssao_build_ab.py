"""ssao_main under different build flags, timed in turn in one process (the A/B test of a
kernel change that a -D switch selects):

    python benchmarks/ssao_build_ab.py [--samples 16] [--size 1920x1080] -- "" "-DSOME_SWITCH=1"

Each argument is a set of extra build options appended to ssao_main's own (the empty
string: as shipped; ``--`` before them, as they start with a dash); they travel in the
``build_flags`` field of the effect's tuning (``gpgpu_fx.effects.ssao.Tuning``). Prints
the best ssao_main device time of each over ``--repeat`` rounds and its ratio to the
first; the box scene, radius 1, inputs on the device. Ratios from one run mean more than
the times: the machine may be shared.
"""

from __future__ import annotations

import argparse

from gpgpu_fx.bench.ssao import timing_frame
from gpgpu_fx.effects import ssao as fx
from gpgpu_fx.runtime import events_ms, get_device


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("flags", nargs="+", help="extra build options per variant ('' = as shipped)")
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--size", default="1920x1080")
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.lower().split("x"))
    dev = get_device()
    _, pos, nrm, _ = timing_frame(w, h, dev)
    base = fx.tuning(a.samples)
    best = {f: float("inf") for f in a.flags}
    for i in range(a.repeat + 1):  # round 0 builds and warms up
        for flags in a.flags:
            tun = base.replace(build_flags=f"{flags} -DAB_VARIANT=1".strip())  # one build per string
            with dev.record() as rec:
                fx.ssao_tuned(pos, nrm, tun, samples=a.samples, radius=1.0, blur=0)
                dev.finish()
            if i:
                best[flags] = min(best[flags], sum(events_ms([e]) for lab, e in rec if lab == "ssao_main"))
    first = best[a.flags[0]]
    print(f"ssao_main, {a.samples} samples, {w}x{h}, best of {a.repeat} in turn")
    for flags, ms in best.items():
        print(f"  {flags or '(as shipped)':30s} {ms:7.1f} ms  {ms / first:5.3f}x")


if __name__ == "__main__":
    main()
