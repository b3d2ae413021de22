"""Runtime: device choice, lazy one-time builds, build errors, the buffer pool."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import gpgpu_fx
from gpgpu_fx import runtime
from gpgpu_fx.errors import BuildError, NoDeviceError
from gpgpu_fx.image import DeviceImage


def test_import_builds_nothing():
    code = ("import gpgpu_fx, gpgpu_fx.registry as r; r.all_effects(); "
            "from gpgpu_fx import runtime; print(runtime._default is None)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"  # importing every effect creates no context, builds nothing


def test_default_is_pocl_cpu_and_specs_select():
    devs = runtime.list_devices()
    assert devs, "PoCL should always be there"
    d = runtime.get_device()
    assert d.is_cpu and "portable computing language" in d.info.platform.lower()
    assert runtime.Device(0).info.index == 0
    assert "pthread" in runtime.Device("PTHREAD").info.label.lower()  # case-insensitive substring
    with pytest.raises(NoDeviceError, match="devices are"):
        runtime.Device("no-such-device-xyz")
    with pytest.raises(NoDeviceError, match="out of range"):
        runtime.Device(str(len(devs) + 5))


def test_env_var_selects(monkeypatch):
    monkeypatch.setenv(runtime.ENV_VAR, "no-such-device-xyz")
    monkeypatch.setattr(runtime, "_default", None)
    with pytest.raises(NoDeviceError):
        runtime.get_device()


def test_program_built_once_per_process():
    dev = runtime.Device()
    img = np.zeros((8, 8, 4), np.uint8)
    for _ in range(3):
        gpgpu_fx.grayscale(DeviceImage.from_numpy(img, dev), "rec601")
    assert dev.build_count == 1
    gpgpu_fx.grayscale(DeviceImage.from_numpy(img, dev), "seed")  # another -DMETHOD program
    assert dev.build_count == 2


def test_build_error_carries_log(tmp_path, monkeypatch):
    (tmp_path / "bad.cl").write_text("__kernel void k(__global float* x) { x[0] = undefined_name; }\n")
    monkeypatch.setattr(runtime, "kernel_dir", lambda: tmp_path)
    dev = runtime.Device()
    with pytest.raises(BuildError) as e:
        dev.kernel("bad.cl", "k")
    assert "bad.cl" in str(e.value) and "undefined_name" in str(e.value)


def test_pool_reuses_buffers_in_a_chain():
    dev = runtime.Device()
    img = DeviceImage.from_numpy(np.zeros((64, 64, 4), np.uint8), dev)
    in_use = dev.pool.in_use
    out = gpgpu_fx.grayscale(img, keep_channels=True)
    first = dev.pool.allocations
    del out  # back to the pool
    for _ in range(4):
        out = gpgpu_fx.grayscale(img, keep_channels=True)
        del out
    assert dev.pool.allocations == first  # every later output reused the first one's buffer
    assert dev.pool.in_use == in_use


def test_launch_pads_global_size_and_kernel_guards():
    # 1-pixel and prime-sized images: padded work-items must not write past the end
    for shape in [(1, 1, 4), (7, 13, 4), (1, 8193, 4)]:
        img = np.random.default_rng(0).integers(0, 256, shape, dtype=np.uint8)
        out = gpgpu_fx.grayscale(img, "rec601")
        assert out.shape == shape[:2]
        img = img.astype(np.int64)
        ref = (img[..., 0] * 19595 + img[..., 1] * 38470 + img[..., 2] * 7471 + 32768) >> 16
        assert np.abs(out.astype(int) - ref).max() <= 1


def test_profiling_events_recorded():
    dev = runtime.get_device()
    img = DeviceImage.from_numpy(np.zeros((32, 32, 4), np.uint8), dev)
    with dev.record() as rec:
        gpgpu_fx.grayscale(img)
    assert len(rec) == 1 and rec[0][0] == "gray_rgba8"
    assert runtime.events_ms(rec) >= 0.0


def test_device_image_roundtrip_and_like():
    a = np.arange(24, dtype=np.float32).reshape(2, 3, 4)
    d = DeviceImage.from_numpy(a)
    assert np.array_equal(d.to_numpy(), a)
    assert d.like(channels=1).shape == (2, 3) and d.like().shape == (2, 3, 4)
    with pytest.raises(gpgpu_fx.GpgpuFxError):
        DeviceImage.from_numpy(np.zeros(5))


def test_dropped_image_outlives_its_queued_kernels():
    """An image made from a temporary array and dropped before its kernels ran (the call
    returns before the queue does) must not let them read freed memory."""
    import gpgpu_fx as fx

    f = np.random.default_rng(0).random((360, 640, 4)).astype(np.float16)
    ref = fx.mlaa(f)
    for _ in range(4):
        out = fx.mlaa(DeviceImage.from_numpy(f.copy()))  # the copy and its image die here
        junk = [np.full(f.shape, 7.0, np.float16) for _ in range(4)]  # reuse freed memory
        np.testing.assert_array_equal(out.to_numpy(), ref)
        del junk
