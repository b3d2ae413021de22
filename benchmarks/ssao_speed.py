"""SSAO device time at one frame size, the variants timed in turn within every repeat so a
busy machine slows them alike (the issue's speed bar: 1920x1080, 16 samples), and what
the compiler made of ssao_main:

    python benchmarks/ssao_speed.py [WIDTHxHEIGHT] [--repeat N] [--target-cpu znver3]

Prints the CPU model PoCL compiles for (its ``-target-cpu``, from ``POCL_DEBUG``), what
LLVM's loop vectoriser said about ssao_main's work-item loop (``POCL_VECTORIZER_REMARKS``;
ssao_main computes 8 or 16 pixels per work-item in explicit vector arithmetic, so its SIMD
width does not hang on that decision) and, where ``objdump`` exists, the share of its
floating-point instructions that are packed (ymm/zmm). Then ms per megapixel (best of N)
and the ratio to the default call.

``--target-cpu CPU`` also times the default call with every kernel compiled for another CPU
model, as PoCL would compile it there: PoCL 3.0 has no option for its target CPU, so the
kernels are built once in a fresh PoCL cache with their LLVM bitcode kept
(``POCL_LEAVE_KERNEL_COMPILER_TEMP_FILES``), each work-group function's bitcode is compiled
again by ``llc -mcpu=CPU`` (LLVM of PoCL's own version) and linked by ``ld``, and a worker
process times the call on that cache, in turn with the others. It runs on this machine's
CPU, so it shows the code generation of that model (its vector width, 16 registers instead
of 32 without AVX-512, its scheduling), not that CPU's own speed. The worker's output is
compared with the host build's, bit for bit; ``--target-cpu`` of the host's own model (PoCL's
``-target-cpu`` above) is the control, what the worker and llc cost by themselves. (A
``target("arch=...")`` attribute on the kernel does not do this: PoCL inlines the kernel into
its work-group function, which is compiled for the host.)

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
from gpgpu_fx.image import as_numpy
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
# CPU models LLVM knows with AVX2 (--target-cpu takes these: the host's build of the kernels
# already holds the AVX2 gather's intrinsic)
AVX2 = ("haswell", "broadwell", "skylake", "skylake-avx512", "cascadelake", "icelake-client",
        "icelake-server", "tigerlake", "rocketlake", "sapphirerapids", "alderlake", "znver1",
        "znver2", "znver3", "znver4")
# ... and with AVX-512 (where the device would report a native float vector of 16)
AVX512 = ("skylake-avx512", "cascadelake", "icelake-client", "icelake-server", "tigerlake",
          "rocketlake", "sapphirerapids", "znver4")

_PROBE = """
import sys
from gpgpu_fx.bench.ssao import timing_frame
from gpgpu_fx.effects import ssao as fx
from gpgpu_fx.image import as_numpy
from gpgpu_fx.runtime import get_device
dev = get_device()
_, pos, nrm, _ = timing_frame(64, 48, dev)
fx.ssao_tuned(pos, nrm, fx.tuning(16).replace(lanes=int(sys.argv[1])),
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
print("ready", flush=True)
for line in sys.stdin:
    with dev.record() as rec:
        gpgpu_fx.ssao(pos, nrm, radius=1.0)
        dev.finish()
    print(events_ms(rec), flush=True)
"""

# the default call of this checkout at ssao_main's width on another CPU model (argv: scene,
# lanes, where to save the output; "build" as a fourth argument: call once and stop)
_TARGET = """
import sys
import numpy as np
from gpgpu_fx.effects import ssao as fx
from gpgpu_fx.image import DeviceImage, as_numpy
from gpgpu_fx.runtime import events_ms, get_device
dev = get_device()
d = np.load(sys.argv[1])
pos, nrm = (DeviceImage.from_numpy(d[k], dev) for k in ("position", "normal"))
tun = fx.tuning(16).replace(lanes=int(sys.argv[2]))
out = as_numpy(fx.ssao_tuned(pos, nrm, tun, radius=1.0, blur=2))
if len(sys.argv) > 4:
    sys.exit()
np.save(sys.argv[3], out)
print("ready", flush=True)
for line in sys.stdin:
    with dev.record() as rec:
        fx.ssao_tuned(pos, nrm, tun, radius=1.0, blur=2)
        dev.finish()
    print(events_ms(rec), flush=True)
"""


class Worker:
    """A worker process that times one call per request (``time()``: its device time in ms)."""

    what = "worker"

    def start(self, args: list[str], env: dict | None = None) -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", *args], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True, env=env)
        if self.proc.stdout.readline().strip() != "ready":
            sys.exit(f"ssao_speed: the {self.what} did not start (see its error above)")

    def time(self) -> float:
        self.proc.stdin.write("\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            sys.exit(f"ssao_speed: the {self.what} stopped (see its error above)")
        return float(line)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


class FirstRelease(Worker):
    """Another commit's package in a worker process, its default call. The commit's
    ``gpgpu_fx`` and ``clkernels`` come from ``git archive`` into a temporary folder, laid out
    as the package installs them."""

    what = "first release's worker"

    def __init__(self, rev: str, scene_file: Path, tmp: Path):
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
        self.start([_FIRST, str(pkg), str(scene_file)])


class TargetBuild(Worker):
    """The default call with every kernel compiled for CPU model ``cpu`` (see the module's
    docstring), in a worker process; ``output`` is its AO, ``report`` what the build holds."""

    what = "target CPU's worker"

    def __init__(self, cpu: str, scene_file: Path, tmp: Path):
        self.cpu, self.lanes = cpu, target_lanes(cpu)
        cache = tmp / f"pocl-{cpu}"
        env = dict(os.environ, POCL_CACHE_DIR=str(cache))
        args = [_TARGET, str(scene_file), str(self.lanes), str(tmp / f"{cpu}.npy")]
        subprocess.run([sys.executable, "-c", *args, "build"], check=True,
                       env=dict(env, POCL_LEAVE_KERNEL_COMPILER_TEMP_FILES="1"))
        self.rebuilt = rebuild_kernels(cache, cpu)
        self.start(args, env)
        fresh = [so for so in cache.rglob("*.so") if so not in self.rebuilt]
        if fresh:  # PoCL compiled again (another specialisation) for the host: not that CPU's code
            sys.exit(f"ssao_speed: PoCL built {', '.join(so.name for so in fresh)} again after "
                     f"the rebuild for {cpu}; its timing would be the host's code")
        self.output = np.load(tmp / f"{cpu}.npy")
        main_so = next(so for so in self.rebuilt if so.name == "ssao_main.so")
        self.report = dict(target_cpu=[f"{cpu} (llc)"], loops=[], packed=_packed(main_so),
                           avx512=_avx512_count(main_so))


def llvm_major() -> int | None:
    """The LLVM major version PoCL was built with (from its platform version string)."""
    import pyopencl as cl

    for p in cl.get_platforms():
        m = re.search(r"LLVM (\d+)\.", p.version)
        if "pocl" in p.version.lower() and m:
            return int(m.group(1))
    return None


def rebuild_kernels(cache: Path, cpu: str) -> list[Path]:
    """Compile every kernel of a PoCL cache again for ``cpu``: its work-group bitcode
    (``parallel.bc``, kept by ``POCL_LEAVE_KERNEL_COMPILER_TEMP_FILES``) by ``llc -mcpu``,
    linked by ``ld`` into the shared object PoCL loads. Returns the rebuilt objects."""
    llc = shutil.which(f"llc-{llvm_major()}") or shutil.which("llc")
    if not llc or not shutil.which("ld"):
        sys.exit("ssao_speed: --target-cpu needs llc (of PoCL's LLVM version) and ld "
                 "(Debian: apt install llvm binutils)")
    ver = subprocess.run([llc, "--version"], capture_output=True, text=True).stdout
    m = re.search(r"LLVM version (\d+)\.", ver)
    if not m or int(m.group(1)) != llvm_major():
        sys.exit(f"ssao_speed: {llc} is LLVM {m.group(1) if m else '?'}, PoCL's is "
                 f"{llvm_major()}: it cannot read PoCL's bitcode")
    known = subprocess.run([llc, "-march=x86-64", "-mcpu=help"], capture_output=True, text=True)
    if not re.search(rf"^\s+{re.escape(cpu)}\s", known.stdout + known.stderr, re.M):
        sys.exit(f"ssao_speed: {llc} (LLVM {m.group(1)}) does not know the CPU model {cpu}")
    out = []
    for bc in cache.rglob("parallel.bc"):
        so = bc.parent / f"{bc.parent.parent.name}.so"
        obj = bc.with_suffix(f".{cpu}.o")
        subprocess.run([llc, "-O3", f"-mcpu={cpu}", "-relocation-model=pic", "-filetype=obj",
                        str(bc), "-o", str(obj)], check=True)
        subprocess.run(["ld", "-shared", str(obj), "-o", str(so), "-lc"], check=True)
        out.append(so)
    if not any(so.name == "ssao_main.so" for so in out):
        sys.exit(f"ssao_speed: no bitcode of ssao_main in {cache}")
    return out


def _avx512_count(so: Path) -> int | None:
    """AVX-512 instructions (zmm, ymm16-31, mask registers) in a kernel's work-group functions."""
    if not shutil.which("objdump"):
        return None
    asm = subprocess.run(["objdump", "-d", "--no-show-raw-insn", str(so)], capture_output=True,
                         text=True).stdout
    n, wg = 0, False
    for line in asm.splitlines():
        if line.endswith(">:"):
            wg = "_workgroup" in line
        elif wg and re.search(r"%zmm|%ymm(1[6-9]|2\d|3[01])|%k[1-7]", line):
            n += 1
    return n


def target_lanes(cpu: str) -> int:
    """ssao_main's pixels per work-item on a device of that CPU model."""
    return 16 if cpu in AVX512 else 8


def compile_report(lanes: int) -> dict:
    """Build ssao_main in a fresh PoCL cache in a subprocess, twice: the second time with
    only ssao_main's compiled file removed, so the remarks and the debug output are its
    own. Returns the target CPU, the vectoriser's remarks and the packed share."""
    tmp = Path(tempfile.mkdtemp(prefix="ssao-speed-"))
    env = dict(os.environ, POCL_CACHE_DIR=str(tmp))
    try:
        subprocess.run([sys.executable, "-c", _PROBE, str(lanes)], env=env, capture_output=True, check=True)
        for d in tmp.rglob("ssao_main"):
            if d.is_dir():
                shutil.rmtree(d)
        env.update(POCL_DEBUG="all", POCL_VECTORIZER_REMARKS="1")
        p = subprocess.run([sys.executable, "-c", _PROBE, str(lanes)], env=env, capture_output=True, text=True)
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
    pk = rep["packed"]
    share = f"{100 * pk['packed'] / max(1, pk['packed'] + pk['scalar']):.0f}% of its floating-point " \
            f"instructions packed" if pk else "objdump not found: packed share unknown"
    if "avx512" in rep:  # rebuilt by llc: PoCL's loop vectoriser ran for the host model
        loops = (f"code generation only (llc), {rep['avx512']} AVX-512 instructions in its "
                 f"work-group functions")
    else:
        vec = sum(r.startswith("vectorized loop") for r in rep["loops"])
        why = sorted(set(r for r in rep["loops"] if not r.startswith("vectorized loop")))
        loops = (f"LLVM's loops in ssao_main: {vec} vectorised, {len(rep['loops']) - vec} not"
                 + (f" ({'; '.join(why[:2])})" if why else ""))
    return (f"  {name}: -target-cpu {', '.join(rep['target_cpu']) or '?'}; {loops}; ssao_main "
            f"computes {lanes} pixels per work-item in float{lanes}, {share}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("size", nargs="?", default="1920x1080")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--target-cpu", default=None, metavar="CPU", choices=AVX2,
                    help="also time the default call with every kernel compiled for this CPU "
                         "model by llc (e.g. znver3; needs llc of PoCL's LLVM version and ld)")
    ap.add_argument("--first-release", nargs="?", const="8974037", default=None, metavar="REV",
                    help="also time the default call of this commit's package (default 8974037)")
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.lower().split("x"))
    dev = get_device()
    print(f"ssao_main as compiled on {dev.info.label}:")
    lanes = fx.main_lanes(dev, fx.tuning(16))
    print(_describe("host", compile_report(lanes), lanes))
    scene, pos, nrm, back = timing_frame(w, h, dev)

    def call(opts: dict):
        kw = _kw(opts, back)
        tun = fx.tuning(kw.get("samples", 16), "back_position" in kw).replace(lanes=kw.pop("lanes", 0))
        return lambda: fx.ssao_tuned(pos, nrm, tun, radius=1.0, **dict(dict(blur=2), **kw))

    calls = {k: call(v) for k, v in VARIANTS.items()}
    first_name = f"first release ({a.first_release}), its default"
    target_name = f"16 samples, blur 2, built for {a.target_cpu}"
    with tempfile.TemporaryDirectory(prefix="ssao-speed-") as tmp:
        scene_file = Path(tmp) / "scene.npz"
        np.savez(scene_file, position=scene.position, normal=scene.normal)
        workers = {}
        if a.target_cpu:
            tb = workers[target_name] = TargetBuild(a.target_cpu, scene_file, Path(tmp))
            print(_describe(a.target_cpu, tb.report, tb.lanes))
            same = np.array_equal(tb.output, as_numpy(calls["16 samples, blur 2 (default)"]()), equal_nan=True)
            print(f"  {a.target_cpu}'s output is {'the same as' if same else 'NOT the same as'} the host "
                  f"build's, bit for bit")
        if a.first_release:
            workers[first_name] = FirstRelease(a.first_release, scene_file, Path(tmp))
        best = dict.fromkeys(list(calls) + list(workers), float("inf"))
        for i in range(a.repeat + 1):  # round 0 builds and warms up
            rnd = time_interleaved(calls, repeat=1, warmup=0, device=dev)
            for k, wk in workers.items():
                rnd[k] = (wk.time(), 0.0, None)
            if i:
                for k, (ms, _, _) in rnd.items():
                    best[k] = min(best[k], ms)
        for wk in workers.values():
            wk.close()
    mp = w * h / 1e6
    base = best["16 samples, blur 2 (default)"]
    print(f"ssao at {w}x{h}, best of {a.repeat} in turn (device time, every kernel of the call)")
    for name, ms in best.items():
        print(f"  {name:44s} {ms / mp:6.1f} ms/MP   {ms / base:5.2f}x")
    if a.first_release:
        print(f"  the default call is {base / best[first_name]:.2f}x the first release's default")


if __name__ == "__main__":
    main()
