"""Fault injection: full disks, signals mid-batch, two batches on one folder, paths that
cannot be written, inputs that are not files.

The full disk is a small tmpfs when the test can mount one (CI runs as root), else a
patched writer that fails with ENOSPC at the Nth byte; both run where they can. What
must hold: no good file is ever replaced by a bad one, every failed write gives exit 1
and one line, no temporary file is left, and two concurrent batches both finish with
every frame correct.
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import gpgpu_fx
from gpgpu_fx import io as gio
from gpgpu_fx.errors import ImageIOError
from gpgpu_fx.pipeline import batch as B
from gpgpu_fx.pipeline.testdata import write_frames
from tests.conftest import ROOT, cli_argv, cli_env, run_cli

SSAO = ROOT / "samples" / "pipelines" / "ssao_composite_mlaa.toml"
HOUSE = ROOT / "samples" / "house.png"
FORMATS = [".png", ".jpg", ".bmp", ".tga", ".exr", ".tif"]


def _temps(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*") if gio.TEMP_MARK in p.name)


def _one_line(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


def _noise(shape, seed=0):
    return np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)


# -- the two kinds of full disk ----------------------------------------------------------

class Tmpfs:
    """A small tmpfs, mounted for the test (root only) and filled on demand."""

    kind = "tmpfs"

    def __init__(self, folder: Path, size_kb: int = 640):
        self.folder = folder
        folder.mkdir()
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_kb}k", "tmpfs", str(folder)],
                           capture_output=True, text=True)
        if r.returncode:
            pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")

    def fill(self, leave: int = 0) -> None:
        """Fill the disk, leaving about ``leave`` bytes."""
        st = os.statvfs(self.folder)
        free = st.f_bavail * st.f_frsize
        with open(self.folder / "filler", "wb", buffering=0) as f:
            try:
                f.write(b"\0" * max(0, free - leave))
                while leave == 0:
                    f.write(b"\0" * 4096)
            except OSError as exc:
                assert exc.errno == errno.ENOSPC

    def close(self) -> None:
        subprocess.run(["umount", "-l", str(self.folder)], capture_output=True)


class PatchedWriter:
    """A writer that fails with ENOSPC at the Nth byte (monkeypatched, in-process)."""

    kind = "patched"

    def __init__(self, folder: Path, monkeypatch):
        self.folder = folder
        folder.mkdir()
        self.mp = monkeypatch
        self.room: int | None = None
        real = gio._copy_fd

        def copy(src: int, dst: int, size: int) -> int:
            if self.room is None or size <= self.room:
                if self.room is not None:
                    self.room -= size
                return real(src, dst, size)
            os.write(dst, os.pread(src, self.room, 0))  # the bytes that fit, then the error
            self.room = 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def write(fd: int, data: bytes) -> int:
            if self.room is None or len(data) <= self.room:
                if self.room is not None:
                    self.room -= len(data)
                return real_write(fd, data)
            os.write(fd, bytes(data[: self.room]))
            self.room = 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        real_write = gio._write_bytes
        monkeypatch.setattr(gio, "_copy_fd", copy)
        monkeypatch.setattr(gio, "_write_bytes", write)

    def fill(self, leave: int = 0) -> None:
        self.room = leave

    def close(self) -> None:
        pass


@pytest.fixture(params=["tmpfs", "patched"])
def disk(request, tmp_path, monkeypatch):
    if request.param == "tmpfs":
        if os.geteuid() != 0 or shutil.which("mount") is None:
            pytest.skip("mounting a tmpfs needs root (CI has it); the patched writer covers this")
        d = Tmpfs(tmp_path / "full")
    else:
        if not gio._MEMFD:
            pytest.skip("the patched writer hooks the memfd copy (Linux)")
        d = PatchedWriter(tmp_path / "full", monkeypatch)
    yield d
    d.close()


def _cli(disk, *args) -> tuple[int, str]:
    """Run the CLI: a subprocess for the tmpfs, in-process for the patched writer."""
    if disk.kind == "tmpfs":
        r = run_cli(*args)
        return r.returncode, r.stderr
    return _main(args)


# -- full disk -----------------------------------------------------------------------------

def test_full_disk_keeps_every_old_file(disk):
    """Each format, and a multi-part EXR: the write fails in one line, the old file is
    byte for byte what it was, no temporary is left."""
    old = {}
    for ext in FORMATS:
        p = disk.folder / f"keep{ext}"
        gpgpu_fx.write_image(p, np.full((4, 4, 3), 7, np.uint8))
        old[p] = p.read_bytes()
    multi = disk.folder / "parts.exr"
    gio.write_parts(multi, [gio.Image(np.zeros((4, 4), np.float16), gio.ImageMeta(["Y"], part="a"))])
    old[multi] = multi.read_bytes()
    disk.fill()
    big = _noise((160, 160, 3))
    for p in old:
        with pytest.raises(ImageIOError) as e:
            if p == multi:
                parts = [gio.Image(big.astype(np.float16), gio.ImageMeta(["R", "G", "B"], part=n)) for n in "ab"]
                gio.write_parts(p, parts)
            else:
                gpgpu_fx.write_image(p, big)
        msg = str(e.value)
        assert "\n" not in msg and "no space left on device" in msg and f"{p.name} is unchanged" in msg
        assert gio.TEMP_MARK not in msg  # names the output, not the temporary
        assert p.read_bytes() == old[p]
    assert _temps(disk.folder) == [] and gio.own_temp_files() == []


def test_full_disk_partway(disk):
    """The disk fills in the middle of a file: still the old file, still no temporary."""
    p = disk.folder / "keep.png"
    gpgpu_fx.write_image(p, np.zeros((4, 4), np.uint8))
    before = p.read_bytes()
    disk.fill(leave=20_000)
    with pytest.raises(ImageIOError, match="no space left"):
        gpgpu_fx.write_image(p, _noise((256, 256, 3)))
    assert p.read_bytes() == before and _temps(disk.folder) == []


def test_cli_on_full_disk_exits_1_with_one_line(disk):
    for ext in (".png", ".jpg", ".exr"):  # libjpeg would exit the process on its own
        out = disk.folder / f"keep{ext}"
        gpgpu_fx.write_image(out, np.zeros((8, 8), np.uint8))
    before = {p: p.read_bytes() for p in disk.folder.iterdir()}
    disk.fill()
    for p in before:
        code, err = _cli(disk, "grayscale", str(HOUSE), "-o", str(p))
        assert code == 1
        line = _one_line(err)
        assert "cannot write" in line and p.name in line and "no space left" in line
        assert p.read_bytes() == before[p]
    assert _temps(disk.folder) == []


def test_bench_json_on_full_disk(disk):
    out = disk.folder / "bench.json"
    disk.fill()
    code, err = _cli(disk, "bench", "grayscale", "--size", "64x64", "--repeat", "1", "--json", str(out))
    assert code == 1 and "cannot write" in err and "no space left" in err
    assert "Traceback" not in err and not out.exists() and _temps(disk.folder) == []


@pytest.fixture(scope="module")
def seq(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("faultseq")
    write_frames(d / "in" / "g.{}.exr", range(1, 7), 48, 80)
    return d


@pytest.fixture(scope="module")
def ref(seq) -> dict[int, np.ndarray]:
    tasks = B.expand([str(seq / "in" / "g.#.exr")], str(seq / "ref" / "o.#.exr"), "1-6")
    assert B.run_local(gpgpu_fx.Pipeline.from_toml(SSAO), tasks).exit_code == 0
    return {t.frame: np.asarray(gpgpu_fx.read_image(t.output)) for t in tasks}


def test_batch_on_full_disk_counts_failed_frames(disk, seq, ref):
    """Good frames already there stay good; frames that do not fit fail (exit 1, one
    line each in the summary); nothing is left half-written."""
    out = disk.folder
    for f in (1, 2):
        shutil.copy(seq / "ref" / f"o.{f:04d}.exr", out / f"o.{f:04d}.exr")
    good = {p.name: p.read_bytes() for p in out.iterdir()}
    disk.fill()
    if disk.kind == "tmpfs":
        r = run_cli("batch", str(SSAO), str(seq / "in" / "g.#.exr"), "-o", str(out / "o.#.exr"),
                    "--frames", "1-6", "--no-progress")
        code, stdout = r.returncode, r.stdout
        assert "Traceback" not in r.stderr
    else:
        tasks = B.expand([str(seq / "in" / "g.#.exr")], str(out / "o.#.exr"), "1-6")
        s = B.run_local(gpgpu_fx.Pipeline.from_toml(SSAO), tasks)
        code, stdout = s.exit_code, s.format()
    assert code == 1
    assert "0 frame(s) written, 0 skipped (already done), 6 failed" in stdout
    fails = [ln for ln in stdout.splitlines() if ln.startswith("frame ")]
    assert len(fails) == 6 and all("no space left on device" in ln for ln in fails)
    for name, data in good.items():
        assert (out / name).read_bytes() == data
    assert sorted(p.name for p in out.iterdir() if p.name != "filler") == ["o.0001.exr", "o.0002.exr"]
    assert _temps(out) == []


# -- paths that cannot be written ----------------------------------------------------------

def test_read_only_folder_and_long_names(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() == 0:  # root writes anywhere: a read-only mount instead
        if shutil.which("mount") is None or subprocess.run(
                ["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(ro)]).returncode:
            pytest.skip("cannot make a read-only folder as root here")
    else:
        ro.chmod(0o555)
    try:
        r = run_cli("grayscale", str(HOUSE), "-o", str(ro / "g.png"))
        assert r.returncode == 1
        line = _one_line(r.stderr)
        assert "g.png" in line and gio.TEMP_MARK not in line
        assert ("read-only" in line or "permission denied" in line) and "nothing was written" in line
    finally:
        if os.geteuid() == 0:
            subprocess.run(["umount", "-l", str(ro)])
        else:
            ro.chmod(0o755)
    # a name near NAME_MAX still works (the temporary's name is shortened), one past it
    # fails in one line naming the output
    ok = tmp_path / ("n" * 250 + ".png")
    gpgpu_fx.write_image(ok, np.zeros((2, 2), np.uint8))
    assert ok.is_file() and _temps(tmp_path) == []
    r = run_cli("grayscale", str(HOUSE), "-o", str(tmp_path / ("n" * 300 + ".png")))
    assert r.returncode == 1
    line = _one_line(r.stderr)
    assert "file name too long" in line and gio.TEMP_MARK not in line


def test_non_regular_outputs_and_inputs_refused(tmp_path):
    """A FIFO given as input or output is refused at once (never read forever), and so
    is /dev/zero or an oversized file as the pipeline."""
    fifo = tmp_path / "pipe.exr"
    os.mkfifo(fifo)
    toml = tmp_path / "p.toml"
    toml.write_text(SSAO.read_text())
    r = run_cli("info", str(fifo), timeout=120)  # the installed command, once
    assert r.returncode == 1 and "FIFO" in _one_line(r.stderr)
    for args in (["grayscale", str(fifo), "-o", str(tmp_path / "o.png")],
                 ["ssao", str(fifo), "-o", str(tmp_path / "o.exr")],
                 ["run", str(toml), str(fifo), "-o", str(tmp_path / "o.exr")],
                 ["bounds", str(fifo)], ["grayscale", str(HOUSE), "-o", str(fifo)]):
        code, err = _main(args)
        assert code == 1 and "FIFO" in _one_line(err), (args, err)
    code, err = _main(["run", "/dev/zero", str(HOUSE), "-o", str(tmp_path / "o.png")])
    assert code == 2 and "not a regular file" in _one_line(err)
    big = tmp_path / "big.toml"
    big.write_text("# x\n" * 400_000)
    code, err = _main(["run", str(big), str(HOUSE), "-o", str(tmp_path / "o.png")])
    assert code == 2 and "KiB" in _one_line(err)


def _main(args) -> tuple[int, str]:
    import contextlib
    import io

    from gpgpu_fx.cli.main import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(list(args))
    return code, err.getvalue()


# -- signals ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def long_seq(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("sigseq")
    write_frames(d / "in" / "g.{}.exr", range(1, 17), 120, 200)
    return d


def _outputs(folder: Path) -> dict[int, Path]:
    return {int(p.name.split(".")[1]): p for p in folder.glob("o.*.exr")}


@pytest.mark.parametrize("sig,code", [(signal.SIGTERM, 143), (signal.SIGINT, 130), (signal.SIGHUP, 129)])
def test_signal_mid_batch(long_seq, tmp_path, sig, code):
    """A signal while frames are in flight: one 'interrupted' line, exit 128 + signal, no
    temporary, every output there is whole; --resume does the rest (after SIGTERM)."""
    out = tmp_path / "out"
    args = [*cli_argv(), "batch", str(SSAO), str(long_seq / "in" / "g.#.exr"),
            "-o", str(out / "o.#.exr"), "--frames", "1-16", "--no-progress"]
    proc = subprocess.Popen(args, cwd=tmp_path, env=cli_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,  # a terminal's Ctrl-C reaches the whole group
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t0 = time.time()
    while len(_outputs(out)) < 2 and proc.poll() is None and time.time() - t0 < 120:
        time.sleep(0.002)
    os.killpg(proc.pid, sig)
    stdout, stderr = proc.communicate(timeout=120)
    done = _outputs(out)
    assert 0 < len(done) < 16, "the batch should have been stopped with frames still to do"
    assert proc.returncode == code, stderr
    assert "interrupted" in _one_line(stderr)
    assert _temps(out) == []
    for p in done.values():
        assert np.asarray(gpgpu_fx.read_image(p)).shape == (120, 200, 5)
    if sig != signal.SIGTERM:
        return
    r = run_cli(*args[len(cli_argv()):], "--resume")
    assert r.returncode == 0, r.stderr
    assert f"{16 - len(done)} frame(s) written, {len(done)} skipped" in r.stdout


def test_dask_interrupt_is_quiet(seq, tmp_path):
    """Ctrl-C on a Dask batch: the workers ignore it, the client shuts them down, one line."""
    pytest.importorskip("distributed")
    out = tmp_path / "out"
    args = [*cli_argv(), "batch", str(SSAO), str(seq / "in" / "g.#.exr"),
            "-o", str(out / "o.#.exr"), "--frames", "1-6", "--no-progress", "--scheduler", "dask",
            "--workers", "2"]
    proc = subprocess.Popen(args, cwd=tmp_path, env=cli_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t0 = time.time()
    while not _outputs(out) and proc.poll() is None and time.time() - t0 < 120:
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the batch finished before the interrupt")
    assert proc.returncode == 130 and "interrupted" in _one_line(stderr)
    assert _temps(out) == []


def test_interrupt_stops_a_long_kernel_launch():
    """Device.launch_sliced splits a long launch into slices with the same result, so an
    interrupt stops it within a slice (the host waits for one slice at a time)."""
    from gpgpu_fx import runtime
    from gpgpu_fx.effects.cellular import cellular

    dev = runtime.get_device()
    whole = cellular((64, 48), 12, search="brute", device=dev)
    old = runtime.SLICE_WORK
    runtime.SLICE_WORK = 64 * 48 * 144 // 5  # five slices
    try:
        with dev.record() as rec:
            sliced = cellular((64, 48), 12, search="brute", device=dev)
    finally:
        runtime.SLICE_WORK = old
    assert sum(1 for label, _ in rec if label == "cellular brute") >= 5
    np.testing.assert_array_equal(sliced, whole)


def test_ctrl_c_during_kernel_exits_promptly(tmp_path):
    """Ctrl-C while a long brute-force cellular kernel runs: exit 130, one line, no output
    and no temporary (the host waits in slices and in interruptible sleeps)."""
    out = tmp_path / "c.exr"
    proc = subprocess.Popen([*cli_argv(), "cellular", "-o", str(out),
                             "--size", "2048x2048", "--cells", "200", "--search", "brute"],
                            cwd=tmp_path, env=cli_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t0 = time.time()
    while _cpu_seconds(proc.pid) < 1.5 and proc.poll() is None and time.time() - t0 < 120:
        time.sleep(0.05)  # imports and the build take less CPU than this: it is in the kernel
    os.killpg(proc.pid, signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "interrupted" in _one_line(stderr)
    assert not out.exists() and _temps(tmp_path) == []


def _cpu_seconds(pid: int) -> float:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


# -- two runs on one folder ------------------------------------------------------------------

def test_two_batches_share_a_folder(seq, ref, tmp_path):
    """Two batches (and then a run with --resume beside a fresh one) write the same
    frames into one folder at once: both finish, every frame is right, no temporary is
    left (each removes only its own)."""
    out = tmp_path / "out"
    base = [*cli_argv(), "batch", str(SSAO), str(seq / "in" / "g.#.exr"), "-o", str(out / "o.#.exr"),
            "--frames", "1-6", "--no-progress", "--in-flight", "1", "--writers", "1"]
    for second in ([], ["--resume"]):
        shutil.rmtree(out, ignore_errors=True)
        procs = [subprocess.Popen(base + extra, cwd=tmp_path, env=cli_env(), stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True) for extra in ([], second)]
        res = [p.communicate(timeout=300) for p in procs]
        for p, (so, se) in zip(procs, res):
            assert p.returncode == 0, se
            assert ", 0 failed," in so.splitlines()[0], so
        outs = _outputs(out)
        assert sorted(outs) == list(range(1, 7)) and _temps(out) == []
        for f, path in outs.items():
            np.testing.assert_array_equal(np.asarray(gpgpu_fx.read_image(path)), ref[f])


def test_stale_temps_removed_live_ones_kept(seq, tmp_path):
    """A batch removes temporaries of dead processes on this host, never a live one's."""
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        stale = out / f".o.0001.exr.{gio.TEMP_MARK}-{gio._HOST}-{dead}-00000000.exr"
        live = out / f".o.0001.exr.{gio.TEMP_MARK}-{gio._HOST}-{sleeper.pid}-00000000.exr"
        stale.write_bytes(b"x")
        live.write_bytes(b"y")
        tasks = B.expand([str(seq / "in" / "g.#.exr")], str(out / "o.#.exr"), "1-2")
        assert B.run_local(gpgpu_fx.Pipeline.from_toml(SSAO), tasks).exit_code == 0
        assert not stale.exists() and live.read_bytes() == b"y"
    finally:
        sleeper.kill()
        sleeper.wait()
