"""SSAO device time at one frame size, the variants timed in turn within every repeat so a
busy machine slows them alike (the issue's speed bar: 1920x1080, 16 samples), and what
the compiler made of ssao_main:

    python benchmarks/ssao_speed.py [WIDTHxHEIGHT] [--repeat N] [--target-cpu znver3]

Prints the CPU model PoCL compiles for (its ``-target-cpu``, from ``POCL_DEBUG``), what
LLVM's loop vectoriser said about ssao_main's work-item loop (``POCL_VECTORIZER_REMARKS``;
ssao_main computes eight pixels per work-item in explicit float8 arithmetic, so its SIMD
width does not hang on that decision) and, where ``objdump`` exists, the share of its
floating-point instructions that are packed (ymm/zmm). Then ms per megapixel (best of N)
and the ratio to the default call. ``--target-cpu`` also builds ssao_main for another CPU
model's code generation and cost tables (``-DGFX_TARGET_ARCH``, clkernels/common.h) and
times it beside the host's: what would change on, say, a Zen 3 (``znver3``).

The scene is the analytic boxes before a wall, radius 1, inputs already on the device.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from gpgpu_fx.bench.ssao import _kw, timing_frame
from gpgpu_fx.effects import ssao as fx
from gpgpu_fx.runtime import get_device
from gpgpu_fx.timing import time_interleaved

VARIANTS = {
    "16 samples, blur 2 (default)": {},
    "16 samples, no blur": dict(blur=0),
    "8 samples, blur 2": dict(samples=8),
    "32 samples, blur 2": dict(samples=32),
    "16 half-res, blur 2": dict(half_res=True),
    "16 + back faces": dict(back=True),
}
# CPU models LLVM knows with AVX2 (the gather instruction): the arch flag keeps the gather
AVX2 = ("haswell", "broadwell", "skylake", "skylake-avx512", "cascadelake", "icelake-server",
        "sapphirerapids", "alderlake", "znver1", "znver2", "znver3", "znver4")

_PROBE = """
import sys
from gpgpu_fx.bench.ssao import timing_frame
from gpgpu_fx.effects import ssao as fx
from gpgpu_fx.runtime import get_device
dev = get_device()
_, pos, nrm, _ = timing_frame(64, 48, dev)
fx.ssao_tuned(pos, nrm, fx.tuning(16).replace(build_flags=sys.argv[1]), radius=1.0, blur=0)
dev.finish()
"""


def arch_flags(cpu: str | None) -> str:
    """ssao_main's extra build options for another CPU model."""
    if not cpu:
        return ""
    return f"-DGFX_TARGET_ARCH={cpu}" + (" -DGFX_TARGET_AVX2=1" if cpu in AVX2 else "")


def compile_report(flags: str) -> dict:
    """Build ssao_main in a fresh PoCL cache in a subprocess, twice: the second time with
    only ssao_main's compiled file removed, so the remarks and the debug output are its
    own. Returns the target CPU, the vectoriser's remarks and the packed share."""
    tmp = Path(tempfile.mkdtemp(prefix="ssao-speed-"))
    env = dict(os.environ, POCL_CACHE_DIR=str(tmp))
    try:
        subprocess.run([sys.executable, "-c", _PROBE, flags], env=env, capture_output=True, check=True)
        for d in tmp.rglob("ssao_main"):
            if d.is_dir():
                shutil.rmtree(d)
        env.update(POCL_DEBUG="all", POCL_VECTORIZER_REMARKS="1")
        p = subprocess.run([sys.executable, "-c", _PROBE, flags], env=env, capture_output=True, text=True)
        log = p.stdout + p.stderr
        cpu = sorted(set(re.findall(r"-target-cpu (\S+)", log)))
        remarks = re.split(r"<unknown>:0:0: ", log)
        loops = [r.strip()[:80] for r in remarks
                 if re.match(r"(vectorized loop|loop not vectorized:|the cost-model indicates that "
                             r"vectorization)", r.strip())]
        so = next(tmp.rglob("ssao_main.so"), None)
        return dict(target_cpu=cpu, loops=loops, packed=_packed(so) if so else None)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _packed(so: Path) -> dict | None:
    """Counts of scalar and packed floating-point arithmetic instructions in a kernel."""
    if not shutil.which("objdump"):
        return None
    asm = subprocess.run(["objdump", "-d", "--no-show-raw-insn", str(so)], capture_output=True,
                         text=True).stdout
    c = dict(scalar=0, packed=0)
    for m in re.finditer(r"\s(v?(?:add|sub|mul|div|sqrt|min|max|f[n]?m(?:add|sub)\w*?)(ps|ss))\s", asm):
        c["scalar" if m.group(2) == "ss" else "packed"] += 1
    return c


def _describe(name: str, rep: dict) -> str:
    loops = rep["loops"]
    vec = sum(r.startswith("vectorized loop") for r in loops)
    decl = [r for r in loops if not r.startswith("vectorized loop")]
    pk = rep["packed"]
    share = f"{100 * pk['packed'] / max(1, pk['packed'] + pk['scalar']):.0f}% of its floating-point " \
            f"instructions packed" if pk else "objdump not found: packed share unknown"
    why = sorted(set(decl))
    return (f"  {name}: -target-cpu {', '.join(rep['target_cpu']) or '?'}; LLVM's loops in "
            f"ssao_main: {vec} vectorised, {len(decl)} not" + (f" ({'; '.join(why[:2])})" if why else "")
            + f"; ssao_main computes 8 pixels per work-item in float8, {share}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("size", nargs="?", default="1920x1080")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--target-cpu", default=None, metavar="CPU",
                    help="also build and time ssao_main for this CPU model (e.g. znver3)")
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.lower().split("x"))
    dev = get_device()
    print(f"ssao_main as compiled on {dev.info.label}:")
    print(_describe("host", compile_report("")))
    if a.target_cpu:
        print(_describe(a.target_cpu, compile_report(arch_flags(a.target_cpu))))
    _, pos, nrm, back = timing_frame(w, h, dev)

    def call(opts: dict, flags: str = ""):
        kw = _kw(opts, back)
        tun = fx.tuning(kw.get("samples", 16), "back_position" in kw).replace(build_flags=flags)
        return lambda: fx.ssao_tuned(pos, nrm, tun, radius=1.0, **dict(dict(blur=2), **kw))

    calls = {k: call(v) for k, v in VARIANTS.items()}
    if a.target_cpu:
        calls[f"16 samples, blur 2, built for {a.target_cpu}"] = call({}, arch_flags(a.target_cpu))
    res = time_interleaved(calls, repeat=a.repeat, device=dev)
    mp = w * h / 1e6
    base = res["16 samples, blur 2 (default)"][0]
    print(f"ssao at {w}x{h}, best of {a.repeat} (device time, every kernel of the call)")
    for name, (ms, _, _) in res.items():
        print(f"  {name:44s} {ms / mp:6.1f} ms/MP   {ms / base:5.2f}x")


if __name__ == "__main__":
    main()
