"""What a user gets from `pip install`: the package finds its own files wherever it is
installed, declares what it uses, and builds its kernels quietly and without warnings."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

import gpgpu_fx
from gpgpu_fx import _paths, runtime
from tests.conftest import ROOT

PKG = Path(gpgpu_fx.__file__).resolve().parent


def _sources() -> dict[Path, str]:
    """Every Python file of the imported package, the installed CLI included."""
    import gpgpu_fx.cli

    roots = {PKG, Path(gpgpu_fx.cli.__file__).resolve().parent}
    return {p: p.read_text() for r in roots for p in r.rglob("*.py")}


@pytest.mark.skipif(os.environ.get("GPGPU_FX_EXPECT_INSTALLED") != "1",
                    reason="set by .ci/run, which tests a non-editable install")
def test_suite_imports_the_installed_package():
    assert "site-packages" in Path(gpgpu_fx.__file__).parts, gpgpu_fx.__file__
    assert runtime.kernel_dir().resolve() == PKG / "clkernels"
    assert _paths.sample("pipelines", "ssao_composite_mlaa.toml").resolve().is_relative_to(PKG)


def test_run_time_files_come_from_the_package():
    kernels = {p.name for p in runtime.kernel_dir().glob("*.cl")}
    assert {"grayscale.cl", "mlaa.cl", "ssao.cl", "cellular.cl", "noise.cl", "bounds.cl"} <= kernels
    assert (runtime.kernel_dir() / "common.h").is_file()
    assert _paths.sample("house.png").stat().st_size > 0
    for name in ("ssao_composite_mlaa.toml", "grayscale_mlaa.toml", "beachball_depth_ssao.toml"):
        assert _paths.sample("pipelines", name).is_file()
    with pytest.raises(FileNotFoundError, match="it holds: .*grayscale_mlaa.toml"):
        _paths.sample("pipelines", "no_such.toml")


def test_no_path_is_computed_from_a_checkout_layout():
    # files are found through importlib.resources (gpgpu_fx._paths), never beside __file__
    bad = [f"{p.name}:{i}" for p, text in _sources().items()
           for i, line in enumerate(text.splitlines(), 1)
           if "__file__" in line and not line.lstrip().startswith("#")]
    assert not bad, f"checkout-relative paths in the package: {bad}"


def test_every_declared_dependency_is_imported():
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    names = [re.split(r"[<>=!~;\[ ]", d, maxsplit=1)[0] for d in deps]
    modules = metadata.packages_distributions()  # import name -> distributions
    text = "\n".join(_sources().values())
    unused = []
    for dist in names:
        if dist == "pocl-binary-distribution":
            continue  # no import: pyopencl finds the PoCL it ships by itself
        mods = [m for m, dists in modules.items() if dist.lower() in (d.lower() for d in dists)]
        assert mods, f"{dist} is declared but not installed"
        if not any(re.search(rf"^\s*(import|from)\s+{re.escape(m)}\b", text, re.M) for m in mods):
            unused.append(dist)
    assert not unused, f"declared in pyproject.toml but imported nowhere: {unused}"


BUILD_ALL = """
import numpy as np, gpgpu_fx as fx
from gpgpu_fx.scenes import gbuffer
img = (np.arange(16 * 16 * 4) % 251).astype(np.uint8).reshape(16, 16, 4)
fx.grayscale(img); fx.grayscale(img, method="rec601"); fx.grayscale(img.astype(np.float32) / 255)
fx.mlaa(img); fx.mlaa(img.astype(np.float32) / 255)
sc = gbuffer.sphere_on_plane(32, 24)
fx.ssao(sc.position, sc.normal); fx.ssao(sc.position, sc.normal, blur=2)
gbuffer.trace_ao(sc, 1.0, spp=4)
fx.cellular((16, 16), 4); fx.cellular((16, 16), 4, feature="f2-f1", metric="manhattan")
fx.perlin((16, 16), 4.0); fx.improved_noise(np.zeros(4), np.zeros(4), np.zeros(4))
fx.bounds(np.zeros((10, 3), np.float32)); fx.minmax(img)
"""


def test_cold_builds_are_quiet_and_warning_free(tmp_path):
    """A user sees nothing from the compiler; GPGPU_FX_DEBUG=1 shows logs, and they are clean."""
    def run(debug: bool):
        env = dict(os.environ)
        env.pop("GPGPU_FX_DEBUG", None)
        if debug:  # a cold cache, so every program really compiles and logs
            env.update(GPGPU_FX_DEBUG="1", POCL_CACHE_DIR=str(tmp_path / "cache"))
        return subprocess.run([sys.executable, "-P", "-c", BUILD_ALL], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=600)

    # the user's default (the suite's kernel cache; CI's demo step covers a cold one)
    quiet = run(debug=False)
    assert quiet.returncode == 0, quiet.stderr
    assert quiet.stdout == "" and quiet.stderr == ""
    logs = run(debug=True)
    assert logs.returncode == 0, logs.stderr
    assert logs.stderr.count("gpgpu_fx: built ") >= 8  # the logs are really shown
    warned = [ln for ln in logs.stderr.splitlines() if "warning" in ln.lower()]
    assert not warned, "kernel build warnings:\n" + "\n".join(warned)
