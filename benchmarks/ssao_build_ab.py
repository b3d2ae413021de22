"""ssao_main under different build flags, timed in turn in one process (A/B of a kernel
change that a -D switch selects, e.g. the slice kernel's pairing of opposite sides):

    python benchmarks/ssao_build_ab.py [--estimator slice] [--samples 16] -- "-DPAIRED=0" ""

Each argument is a set of extra build options appended to ssao_main's own (the empty
string: as shipped; ``--`` before them, as they start with a dash). Prints the best ssao_main device time of each over ``--repeat``
rounds and its ratio to the first; 1920x1080, the box scene, radius 1, inputs on the
device. Ratios from one run mean more than the times: the machine is shared.
"""

from __future__ import annotations

import argparse
import warnings

from gpgpu_fx.bench.ssao import timing_frame
from gpgpu_fx.effects import ssao as fx
from gpgpu_fx.runtime import events_ms, get_device


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("flags", nargs="+", help="extra build options per variant ('' = as shipped)")
    ap.add_argument("--estimator", choices=("slice", "article"), default=fx.DEFAULT_ESTIMATOR)
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--size", default="1920x1080")
    a = ap.parse_args()
    # a flag that redefines one of ssao_main's own macros makes the compiler warn; the
    # last definition wins, which is the point
    warnings.filterwarnings("ignore", message="Non-empty compiler output")
    w, h = (int(v) for v in a.size.lower().split("x"))
    dev = get_device()
    _, pos, nrm, _ = timing_frame(w, h, dev)
    shipped = fx._main_options
    best = {f: float("inf") for f in a.flags}
    try:
        for i in range(a.repeat + 1):  # round 0 builds and warms up
            for flags in a.flags:
                # a distinct option string is a distinct build (the runtime caches by it)
                fx._main_options = lambda *p, f=flags, **k: f"{shipped(*p, **k)} {f} -DAB_VARIANT=1"
                with dev.record() as rec:
                    fx.ssao(pos, nrm, radius=1.0, samples=a.samples, estimator=a.estimator)
                    dev.finish()
                if i:
                    best[flags] = min(best[flags], sum(events_ms([e]) for lab, e in rec if lab == "ssao_main"))
    finally:
        fx._main_options = shipped
    base = best[a.flags[0]]
    print(f"ssao_main, {a.estimator}, {a.samples} samples, {w}x{h}, best of {a.repeat} in turn")
    for flags, ms in best.items():
        print(f"  {flags or '(as shipped)':30s} {ms:7.1f} ms  {ms / base:5.3f}x")


if __name__ == "__main__":
    main()
