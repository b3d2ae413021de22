"""Batch runs: frame syntax, resume, bad frames, SIGKILL mid-batch then resume, a local
Dask cluster giving the single-process results, and the Beachball sequence."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gpgpu_fx import Pipeline, read_image
from gpgpu_fx.errors import UsageError
from gpgpu_fx.pipeline import batch as B
from gpgpu_fx.pipeline.testdata import write_frames
from tests.conftest import ROOT, cli_argv, cli_env, run_cli

SSAO = ROOT / "samples" / "pipelines" / "ssao_composite_mlaa.toml"
BEACHBALL = ROOT / "samples" / "pipelines" / "beachball_depth_ssao.toml"


@pytest.fixture(scope="module")
def frames(tmp_path_factory) -> Path:
    """Frames 1-6 of a small synthetic G-buffer sequence in in/g.#.exr."""
    d = tmp_path_factory.mktemp("seq")
    write_frames(d / "in" / "g.{}.exr", range(1, 7), 72, 128)
    return d


@pytest.fixture(scope="module")
def reference(frames) -> dict[int, np.ndarray]:
    """Each frame's output from the single-process threaded batch."""
    out = frames / "ref" / "o.#.exr"
    tasks = B.expand([str(frames / "in" / "g.#.exr")], str(out), "1-6")
    summary = B.run_local(Pipeline.from_toml(SSAO), tasks)
    assert summary.exit_code == 0 and summary.count("done") == 6
    return {t.frame: np.asarray(read_image(t.output)) for t in tasks}


def _outputs(folder: Path) -> dict[int, Path]:
    return {int(p.name.split(".")[1]): p for p in folder.glob("o.*.exr")}


# -- frame syntax ----------------------------------------------------------------------

@pytest.mark.parametrize("pattern,want", [
    # oiiotool's rules: # is four digits, @ one, a run adds up; printf %0Nd
    ("in/s.#.exr", "in/s.0007.exr"), ("in/s.%04d.exr", "in/s.0007.exr"),
    ("in/s.@@@@.exr", "in/s.0007.exr"), ("in/s.@.exr", "in/s.7.exr"), ("s_%06d.exr", "s_000007.exr"),
    ("in/s.##.exr", "in/s.00000007.exr"), ("in/s.#@.exr", "in/s.00007.exr"), ("s.%d.exr", "s.7.exr"),
])
def test_frame_path(pattern, want):
    assert B.frame_path(pattern, 7) == want


def test_frame_sets():
    assert B.parse_frames("1-10x3") == [1, 4, 7, 10]
    assert B.parse_frames("1-100x2")[:3] == [1, 3, 5] and len(B.parse_frames("1-100x2")) == 50
    assert B.parse_frames("1,5,10-12") == [1, 5, 10, 11, 12]
    assert B.parse_frames("1-6y3") == [2, 3, 5, 6] and B.parse_frames("3-1") == [1, 2, 3]
    assert B.parse_frames("-3--1") == [-3, -2, -1]
    for bad in ("a-b", "1.5-3", "", "1-", "1-10x0"):
        with pytest.raises(UsageError, match="--frames"):
            B.parse_frames(bad)
    with pytest.raises(UsageError, match="no frame number placeholder"):
        B.expand(["in/shot.exr"], "out/o.#.exr", "1-2")
    with pytest.raises(UsageError, match="2 frame placeholders"):
        B.expand(["in/#/shot.#.exr"], "out/o.#.exr", "1-2")


def test_help_shows_frame_syntax():
    r = run_cli("batch", "--help")
    assert r.returncode == 0 and "# is four digits" in r.stdout and "1-100x2" in r.stdout


def test_frames_found_on_disk(frames):
    tasks = B.expand([str(frames / "in" / "g.#.exr")], str(frames / "x" / "o.#.exr"))
    assert [t.frame for t in tasks] == [1, 2, 3, 4, 5, 6]
    assert tasks[2].inputs == [str(frames / "in" / "g.0003.exr")] and tasks[2].output.endswith("o.0003.exr")


def test_channel_missing_fails_batch_at_once(frames, tmp_path):
    r = run_cli("batch", str(SSAO), str(frames / "in" / "g.#.exr"), "-o", str(tmp_path / "o.#.exr"),
                "--frames", "1-6", "--no-progress", "--set", "depth.channels=ViewLayer.Depth.W")
    assert r.returncode == 1 and "input 'depth'" in r.stderr and "has no channel(s) ViewLayer.Depth.W" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not list(tmp_path.glob("o.*"))


# -- resume and bad frames -------------------------------------------------------------

def test_resume_skips_valid_and_redoes_damaged(frames, reference, tmp_path):
    args = ["batch", str(SSAO), str(frames / "in" / "g.#.exr"), "-o", str(tmp_path / "o.#.exr"),
            "--frames", "1-4", "--no-progress"]
    r = run_cli(*args)
    assert r.returncode == 0, r.stderr
    assert "4 frame(s) written" in r.stdout
    damaged = tmp_path / "o.0002.exr"
    damaged.write_bytes(damaged.read_bytes()[:2000])  # truncated: must not count as done
    r = run_cli(*args[:-3], "--frames", "1-5", "--resume", "--stats", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "2 frame(s) written, 3 skipped" in r.stdout and "peak device memory" in r.stdout
    for f, p in _outputs(tmp_path).items():
        np.testing.assert_array_equal(np.asarray(read_image(p)), reference[f])


def test_bad_frame_reported_rest_done(frames, reference, tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    for f in (1, 2, 4):
        (src / f"g.{f:04d}.exr").write_bytes((frames / "in" / f"g.{f:04d}.exr").read_bytes())
    (src / "g.0003.exr").write_bytes((frames / "in" / "g.0003.exr").read_bytes()[:3000])
    r = run_cli("batch", str(SSAO), str(src / "g.#.exr"), "-o", str(tmp_path / "out" / "o.#.exr"),
                "--frames", "1-5", "--no-progress")
    assert r.returncode == 1
    assert "3 frame(s) written, 0 skipped (already done), 2 failed" in r.stdout
    assert "frame 3 failed: cannot read" in r.stdout and "frame 5 failed: cannot read" in r.stdout
    assert "no such file" in r.stdout and "Traceback" not in r.stderr
    outs = _outputs(tmp_path / "out")
    assert sorted(outs) == [1, 2, 4]
    for f, p in outs.items():
        np.testing.assert_array_equal(np.asarray(read_image(p)), reference[f])


def test_sigkill_mid_batch_then_resume(tmp_path, reference, frames):
    """Kill -9 while frames are in flight: every output there is whole, --resume does the rest."""
    n = 16
    src = tmp_path / "in"
    write_frames(src / "g.{}.exr", range(1, n + 1), 72, 128)
    out = tmp_path / "out"
    args = [*cli_argv(), "batch", str(SSAO), str(src / "g.#.exr"),
            "-o", str(out / "o.#.exr"), "--frames", f"1-{n}", "--no-progress", "--in-flight", "2",
            "--readers", "1", "--writers", "1"]
    proc = subprocess.Popen(args, cwd=tmp_path, env=cli_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    t0 = time.time()
    try:
        while not _outputs(out) and proc.poll() is None and time.time() - t0 < 120:
            time.sleep(0.005)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    done = _outputs(out)
    assert 0 < len(done) < n, "the batch should have been killed with frames still to do"
    for f, p in done.items():  # whole files only: each reads back completely and right
        got = np.asarray(read_image(p))
        np.testing.assert_array_equal(got, reference[f] if f in reference else got)
        assert got.shape == (72, 128, 5)
    r = run_cli(*args[len(cli_argv()):-6], "--resume")
    assert r.returncode == 0, r.stderr
    assert f"{n - len(done)} frame(s) written, {len(done)} skipped" in r.stdout
    final = _outputs(out)
    assert sorted(final) == list(range(1, n + 1))
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporaries left
    for f in reference:
        np.testing.assert_array_equal(np.asarray(read_image(final[f])), reference[f])


# -- Dask ------------------------------------------------------------------------------

def test_dask_two_workers_identical(frames, reference, tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "o.#.exr"
    tasks = B.expand([str(frames / "in" / "g.#.exr")], str(out), "1-6")
    summary = B.run_dask(Pipeline.from_toml(SSAO), tasks, "dask", workers=2)
    assert summary.exit_code == 0 and summary.count("done") == 6
    assert len({r.worker for r in summary.results}) == 2  # both workers took frames
    for t in tasks:
        np.testing.assert_array_equal(np.asarray(read_image(t.output)), reference[t.frame])


def test_existing_dask_cluster_by_address(frames, reference, tmp_path):
    """--scheduler tcp://...: an already running cluster; each worker limits PoCL to its
    share of the cores before its device exists."""
    pytest.importorskip("distributed")
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        tasks = B.expand([str(frames / "in" / "g.#.exr")], str(tmp_path / "o.#.exr"), "1-4")
        summary = B.run_dask(Pipeline.from_toml(SSAO), tasks, cluster.scheduler_address)
        assert summary.exit_code == 0 and summary.count("done") == 4
        for t in tasks:
            np.testing.assert_array_equal(np.asarray(read_image(t.output)), reference[t.frame])

        def device_cus():
            from gpgpu_fx.runtime import get_device
            return get_device().cl_device.max_compute_units

        with Client(cluster) as client:
            share = max(1, (os.cpu_count() or 1) // 2)
            assert set(client.run(device_cus).values()) == {share}


# -- real data -------------------------------------------------------------------------

def test_beachball_sequence_batch(exr_images, tmp_path):
    seq = exr_images / "Beachball" / "multipart.#.exr"
    if not (exr_images / "Beachball" / "multipart.0002.exr").is_file():
        pytest.skip("Beachball multipart frames not present")
    r = run_cli("batch", str(BEACHBALL), str(seq), "-o", str(tmp_path / "bb.#.exr"), "--frames", "1-2",
                "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "2 frame(s) written" in r.stdout
    p = Pipeline.from_toml(BEACHBALL)
    for f in (1, 2):
        src = str(seq).replace("#", f"{f:04d}")
        p.run_files([src], tmp_path / f"single.{f}.exr")
        a, b = read_image(tmp_path / f"bb.{f:04d}.exr"), read_image(tmp_path / f"single.{f}.exr")
        window = read_image(src, "Z", part="depth_left").meta.data_window  # moves per frame
        assert a.meta.channels == ["R", "G", "B", "A", "AO"] and a.meta.data_window == window
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
