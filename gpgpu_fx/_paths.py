"""Where the package's own files and the optional shared test data are found.

Everything the package needs at run time (kernel sources, sample pipelines and images)
ships inside it and is found through :mod:`importlib.resources`, never through a path
computed from a source checkout. The shared data (real OpenEXR files, Cycles G-buffers)
is not part of the package: benchmarks look for it in ``GPGPU_FX_SHARED_DATA``, else in
``../shared/data`` beside the current directory (a developer's checkout), and do without
it when it is absent.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

SHARED_ENV = "GPGPU_FX_SHARED_DATA"


def package_dir(package: str) -> Path:
    """The folder of an installed subpackage (``gpgpu_fx.clkernels``, ``gpgpu_fx.samples``).

    The package is installed as plain files (PoCL's ``-I`` needs a real folder), so its
    resources are a real directory.
    """
    return Path(str(resources.files(package)))


def sample(*parts: str) -> Path:
    """A file shipped in ``gpgpu_fx.samples``, e.g. ``sample("pipelines", "x.toml")``.

    Raises
    ------
    FileNotFoundError
        When the installed package lacks it, naming what the folder holds.
    """
    path = package_dir("gpgpu_fx.samples").joinpath(*parts)
    if not path.is_file():
        have = sorted(p.name for p in path.parent.iterdir()) if path.parent.is_dir() else []
        raise FileNotFoundError(f"{'/'.join(parts)} is not in the installed gpgpu_fx.samples "
                                f"({path.parent}); it holds: {', '.join(have) or 'nothing'}")
    return path


def shared_data(*parts: str) -> Path | None:
    """A path under the shared data folder, or None when that folder or file is absent."""
    env = os.environ.get(SHARED_ENV)
    roots = [Path(env)] if env else [Path.cwd().parent / "shared" / "data"]
    for root in roots:
        p = root.joinpath(*parts)
        if p.exists():
            return p
    return None
