"""SSAO device time at one frame size, the variants timed in turn within every repeat so
a busy machine slows them alike (the issue's speed bar: 1920x1080, 16 samples, no blur).

    python benchmarks/ssao_speed.py [WIDTHxHEIGHT] [--repeat N]

Prints ms per megapixel (best of N) and the ratio to the default call. The scene is the
analytic boxes before a wall, radius 1 (about 200 px on screen at 1080p), inputs already
on the device.
"""

from __future__ import annotations

import argparse

from gpgpu_fx.bench.ssao import _kw, timing_frame
from gpgpu_fx.effects import ssao as fx
from gpgpu_fx.runtime import get_device
from gpgpu_fx.timing import time_interleaved

VARIANTS = {
    "16 samples (default)": {},
    "16, full-res depth only (mips=False)": dict(mips=False),
    "16 article's sum": dict(estimator="article"),
    "16 article's sum, full-res depth only": dict(estimator="article", mips=False),
    "16 + blur 2": dict(blur=2),
    "16 + back faces": dict(back=True),
    "16 half-res": dict(half_res=True),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("size", nargs="?", default="1920x1080")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.lower().split("x"))
    dev = get_device()
    _, pos, nrm, back = timing_frame(w, h, dev)

    def call(opts: dict):
        kw = _kw(opts, back)
        return lambda: fx.ssao(pos, nrm, radius=1.0, **kw)

    res = time_interleaved({k: call(v) for k, v in VARIANTS.items()}, repeat=a.repeat, device=dev)
    mp = w * h / 1e6
    base = res["16 samples (default)"][0]
    print(f"ssao at {w}x{h} on {dev.info.label}, best of {a.repeat} (device time)")
    for name, (ms, _, _) in res.items():
        print(f"  {name:40s} {ms / mp:6.1f} ms/MP   {ms / base:5.2f}x")


if __name__ == "__main__":
    main()
