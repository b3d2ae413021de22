"""SSAO device time at one frame size, the variants timed in turn within every repeat so a
busy machine slows them alike (the issue's speed bar: 1920x1080, 16 samples), and what
the compiler made of ssao_main:

    python benchmarks/ssao_speed.py [WIDTHxHEIGHT] [--repeat N] [--target-cpu znver3]

Prints the CPU model PoCL compiles for (its ``-target-cpu``, from ``POCL_DEBUG``), what
LLVM's loop vectoriser said about ssao_main's work-item loop (``POCL_VECTORIZER_REMARKS``;
ssao_main computes 8 or 16 pixels per work-item in explicit vector arithmetic, so its SIMD
width does not hang on that decision) and, where ``objdump`` exists, the share of its
floating-point instructions that are packed (ymm/zmm). Then ms per megapixel (best of N)
and the ratio to the default call. ``--target-cpu`` also builds ssao_main for another CPU
model's code generation and cost tables (``-DGFX_TARGET_ARCH``, clkernels/common.h) and
times it beside the host's: what would change on, say, a Zen 3 (``znver3``).

``--first-release REV`` also times the first release's default call (``ssao(position,
normal, radius=1)`` of that commit's package, default 8974037, taken from this checkout's
git history) in a worker process, in turn with the others.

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

import numpy as np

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
    "16 samples, blur 2, 8 pixels per work-item": dict(lanes=8),
}
# CPU models LLVM knows with AVX2 (the gather instruction): the arch flag keeps the gather
AVX2 = ("haswell", "broadwell", "skylake", "skylake-avx512", "cascadelake", "icelake-server",
        "sapphirerapids", "alderlake", "znver1", "znver2", "znver3", "znver4")
# ... and with AVX-512 (where the device would report a native float vector of 16)
AVX512 = ("skylake-avx512", "cascadelake", "icelake-server", "sapphirerapids", "znver4")

_PROBE = """
import sys
from gpgpu_fx.bench.ssao import timing_frame
from gpgpu_fx.effects import ssao as fx
from gpgpu_fx.runtime import get_device
dev = get_device()
_, pos, nrm, _ = timing_frame(64, 48, dev)
fx.ssao_tuned(pos, nrm, fx.tuning(16).replace(build_flags=sys.argv[1], lanes=int(sys.argv[2])),
              radius=1.0, blur=0)
dev.finish()
"""


_FIRST = """
import sys
import numpy as np
sys.path.insert(0, sys.argv[1])
import gpgpu_fx
from gpgpu_fx.image import DeviceImage
from gpgpu_fx.runtime import events_ms, get_device
assert gpgpu_fx.__file__.startswith(sys.argv[1]), gpgpu_fx.__file__
dev = get_device()
d = np.load(sys.argv[2])
pos, nrm = (DeviceImage.from_numpy(d[k], dev) for k in ("position", "normal"))
for line in sys.stdin:
    with dev.record() as rec:
        gpgpu_fx.ssao(pos, nrm, radius=1.0)
        dev.finish()
    print(events_ms(rec), flush=True)
"""


class FirstRelease:
    """A worker process running another commit's package: ``time()`` is the device time of
    one default call there. The commit's ``gpgpu_fx`` and ``clkernels`` come from ``git
    archive`` into a temporary folder, laid out as the package installs them."""

    def __init__(self, rev: str, scene, tmp: Path):
        root = Path(__file__).resolve().parent.parent
        pkg = tmp / "pkg"
        pkg.mkdir()
        tar = subprocess.run(["git", "-C", str(root), "archive", rev, "gpgpu_fx", "clkernels"],
                             capture_output=True)
        if tar.returncode:
            sys.exit(f"ssao_speed: cannot read commit {rev} from {root} "
                     f"({tar.stderr.decode().strip()}); pass another --first-release commit")
        subprocess.run(["tar", "-x", "-C", str(pkg)], input=tar.stdout, check=True)
        (pkg / "clkernels").rename(pkg / "gpgpu_fx" / "clkernels")
        (pkg / "gpgpu_fx" / "clkernels" / "__init__.py").touch()
        np.savez(tmp / "scene.npz", position=scene.position, normal=scene.normal)
        self.proc = subprocess.Popen([sys.executable, "-c", _FIRST, str(pkg), str(tmp / "scene.npz")],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def time(self) -> float:
        self.proc.stdin.write("\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            sys.exit("ssao_speed: the first release's worker stopped (see its error above)")
        return float(line)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def arch_flags(cpu: str | None) -> str:
    """ssao_main's extra build options for another CPU model."""
    if not cpu:
        return ""
    return f"-DGFX_TARGET_ARCH={cpu}" + (" -DGFX_TARGET_AVX2=1" if cpu in AVX2 else "")


def target_lanes(cpu: str) -> int:
    """ssao_main's pixels per work-item on a device of that CPU model."""
    return 16 if cpu in AVX512 else 8


def compile_report(flags: str, lanes: int) -> dict:
    """Build ssao_main in a fresh PoCL cache in a subprocess, twice: the second time with
    only ssao_main's compiled file removed, so the remarks and the debug output are its
    own. Returns the target CPU, the vectoriser's remarks and the packed share."""
    tmp = Path(tempfile.mkdtemp(prefix="ssao-speed-"))
    env = dict(os.environ, POCL_CACHE_DIR=str(tmp))
    try:
        subprocess.run([sys.executable, "-c", _PROBE, flags, str(lanes)], env=env, capture_output=True, check=True)
        for d in tmp.rglob("ssao_main"):
            if d.is_dir():
                shutil.rmtree(d)
        env.update(POCL_DEBUG="all", POCL_VECTORIZER_REMARKS="1")
        p = subprocess.run([sys.executable, "-c", _PROBE, flags, str(lanes)], env=env, capture_output=True, text=True)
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


def _describe(name: str, rep: dict, lanes: int) -> str:
    loops = rep["loops"]
    vec = sum(r.startswith("vectorized loop") for r in loops)
    decl = [r for r in loops if not r.startswith("vectorized loop")]
    pk = rep["packed"]
    share = f"{100 * pk['packed'] / max(1, pk['packed'] + pk['scalar']):.0f}% of its floating-point " \
            f"instructions packed" if pk else "objdump not found: packed share unknown"
    why = sorted(set(decl))
    return (f"  {name}: -target-cpu {', '.join(rep['target_cpu']) or '?'}; LLVM's loops in "
            f"ssao_main: {vec} vectorised, {len(decl)} not" + (f" ({'; '.join(why[:2])})" if why else "")
            + f"; ssao_main computes {lanes} pixels per work-item in float{lanes}, {share}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("size", nargs="?", default="1920x1080")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--target-cpu", default=None, metavar="CPU",
                    help="also build and time ssao_main for this CPU model (e.g. znver3)")
    ap.add_argument("--first-release", nargs="?", const="8974037", default=None, metavar="REV",
                    help="also time the default call of this commit's package (default 8974037)")
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.lower().split("x"))
    dev = get_device()
    print(f"ssao_main as compiled on {dev.info.label}:")
    lanes = fx.main_lanes(dev, fx.tuning(16))
    print(_describe("host", compile_report("", lanes), lanes))
    if a.target_cpu:
        tl = target_lanes(a.target_cpu)
        print(_describe(a.target_cpu, compile_report(arch_flags(a.target_cpu), tl), tl))
    scene, pos, nrm, back = timing_frame(w, h, dev)

    def call(opts: dict, flags: str = ""):
        kw = _kw(opts, back)
        lanes = kw.pop("lanes", 0)
        tun = fx.tuning(kw.get("samples", 16), "back_position" in kw).replace(build_flags=flags,
                                                                             lanes=lanes)
        return lambda: fx.ssao_tuned(pos, nrm, tun, radius=1.0, **dict(dict(blur=2), **kw))

    calls = {k: call(v) for k, v in VARIANTS.items()}
    if a.target_cpu:
        calls[f"16 samples, blur 2, built for {a.target_cpu}"] = call(dict(lanes=target_lanes(a.target_cpu)),
                                                                     arch_flags(a.target_cpu))
    first_name = f"first release ({a.first_release}), its default"
    with tempfile.TemporaryDirectory(prefix="ssao-speed-") as tmp:
        first = FirstRelease(a.first_release, scene, Path(tmp)) if a.first_release else None
        best = dict.fromkeys(list(calls) + ([first_name] if first else []), float("inf"))
        for i in range(a.repeat + 1):  # round 0 builds and warms up
            rnd = time_interleaved(calls, repeat=1, warmup=0, device=dev)
            if first:
                rnd[first_name] = (first.time(), 0.0, None)
            if i:
                for k, (ms, _, _) in rnd.items():
                    best[k] = min(best[k], ms)
        if first:
            first.close()
    mp = w * h / 1e6
    base = best["16 samples, blur 2 (default)"]
    print(f"ssao at {w}x{h}, best of {a.repeat} in turn (device time, every kernel of the call)")
    for name, ms in best.items():
        print(f"  {name:44s} {ms / mp:6.1f} ms/MP   {ms / base:5.2f}x")
    if first:
        print(f"  the default call is {base / best[first_name]:.2f}x the first release's default")


if __name__ == "__main__":
    main()
