"""Blender Cycles G-buffers with an AO pass, read into what :func:`gpgpu_fx.ssao` takes.

The files are the layout of ``../shared/data/blender`` (its README) and of
``benchmarks/cycles_scenes.py``: one multi-part OpenEXR with parts ``ViewLayer.Depth``
(planar depth), ``ViewLayer.Position`` and ``ViewLayer.Normal`` (world space) and
``ViewLayer.Ambient Occlusion`` (Cycles' AO pass: 1 = open, rays capped at the AO
distance), and beside it a JSON with the camera (Blender's world matrix: the camera looks
down its local -Z, +Y up; lens and sensor width, fitted horizontally; resolution) and
``ao_distance``.

Typical use::

    g = load(path)
    ao = gpgpu_fx.ssao(g.position, g.normal, depth=g.depth, radius=g.ao_distance)
    err = rmse(ao, g.ao, g.mask)

Renders made by ``benchmarks/cycles_scenes.py`` live in ``benchmarks/data/cycles`` of a
checkout (committed) or in :func:`cache_dir` (``$GPGPU_FX_CYCLES_DIR``, default
``~/.cache/gpgpu_fx/cycles``); :func:`find` lists the files in folders,
:func:`default_folders` says where to look (these two and ``../shared/data/blender``), and
:func:`ceilings` reads what a screen-space ray march reaches on each scene.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ImageIOError
from .._paths import shared_data
from ..io import read_image

PARTS = ("ViewLayer.Depth", "ViewLayer.Position", "ViewLayer.Normal", "ViewLayer.Ambient Occlusion")
FAR = 1e9  # Blender writes sky depth as 1e10: depth at or beyond this is background
ENV = "GPGPU_FX_CYCLES_DIR"


@dataclass(frozen=True)
class CyclesGBuffer:
    """One Cycles G-buffer (all arrays float32 H x W or H x W x 3).

    ``position``/``normal`` are world space (Blender's z-up axes); ``depth`` is planar
    camera depth with background set to inf (so :func:`gpgpu_fx.ssao` treats it as sky);
    ``ao`` is Cycles' AO pass (1 = open, 0 = occluded), 1 on background; ``mask`` is the
    foreground. ``camera`` is the JSON beside the file.
    """

    name: str
    path: Path
    position: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    ao: np.ndarray
    mask: np.ndarray
    ao_distance: float
    camera: dict

    @property
    def shape(self) -> tuple[int, int]:
        return self.depth.shape

    @property
    def fov_x(self) -> float:
        """Horizontal field of view, degrees (sensor fitted horizontally)."""
        return math.degrees(2 * math.atan(self.camera["sensor_width_mm"] / 2 / self.camera["lens_mm"]))

    @property
    def fov_y(self) -> float:
        """Vertical field of view, degrees (square pixels)."""
        h, w = self.shape
        return math.degrees(2 * math.atan(math.tan(math.radians(self.fov_x) / 2) * h / w))

    @property
    def focal_px(self) -> float:
        """Focal length in pixels."""
        return self.shape[1] / 2 / math.tan(math.radians(self.fov_x) / 2)

    def world_to_view(self) -> tuple[np.ndarray, np.ndarray]:
        """Rotation ``R`` and camera position ``eye`` with view = R (x - eye) in this
        package's view space (camera looking down +z, x right, y down)."""
        m = np.asarray(self.camera["camera_matrix_world"], np.float64)
        flip = np.diag([1.0, -1.0, -1.0])  # Blender camera (-Z forward, +Y up) -> +z forward, y down
        return flip @ m[:3, :3].T, m[:3, 3]

    def view_position(self) -> np.ndarray:
        """Positions in view space (H x W x 3 float32); background z = inf."""
        R, eye = self.world_to_view()
        v = (self.position.astype(np.float64) - eye) @ R.T
        v[~self.mask] = (0.0, 0.0, np.inf)
        return v.astype(np.float32)

    def view_normal(self) -> np.ndarray:
        """Normals in view space (H x W x 3 float32); background 0."""
        R, _ = self.world_to_view()
        n = self.normal.astype(np.float64) @ R.T
        n[~self.mask] = 0.0
        return n.astype(np.float32)


def _part(path: Path, part: str) -> np.ndarray:
    return np.asarray(read_image(path, part, dtype=np.float32), np.float32)


def load(path: str | os.PathLike) -> CyclesGBuffer:
    """Read a Cycles G-buffer and its camera JSON.

    Parameters
    ----------
    path
        The ``.exr``; the ``.json`` with the same stem must sit beside it.

    Returns
    -------
    CyclesGBuffer

    Raises
    ------
    ImageIOError
        The file or its JSON is missing or unreadable.
    ChannelError
        A part is missing (the message lists the file's parts).
    """
    path = Path(path)
    meta_path = path.with_suffix(".json")
    try:
        camera = json.loads(meta_path.read_text())
    except FileNotFoundError:
        raise ImageIOError(f"{meta_path}: camera JSON missing beside {path.name}; "
                           "render with benchmarks/cycles_scenes.py, which writes both") from None
    except (OSError, ValueError) as e:
        raise ImageIOError(f"{meta_path}: unreadable camera JSON ({e})") from None
    z = _part(path, PARTS[0])
    z = z[..., 0] if z.ndim == 3 else z
    P = _part(path, PARTS[1])[..., :3]
    N = _part(path, PARTS[2])[..., :3]
    ao = _part(path, PARTS[3])
    ao = ao[..., 0] if ao.ndim == 3 else ao
    mask = np.isfinite(z) & (z > 0) & (z < FAR)
    depth = np.where(mask, z, np.inf).astype(np.float32)
    ao = np.where(mask, ao, 1.0).astype(np.float32)
    return CyclesGBuffer(path.stem, path, np.ascontiguousarray(P), np.ascontiguousarray(N), depth,
                         ao, mask, float(camera["ao_distance"]), camera)




def checkout() -> Path | None:
    """The repository checkout the benchmark data lives in: ``$GPGPU_FX_CHECKOUT`` when set,
    else the current directory when it is one (holds ``benchmarks/data``); None otherwise
    (the installed package does not carry the renders)."""
    env = os.environ.get("GPGPU_FX_CHECKOUT")
    if env:
        return Path(env).resolve()
    cwd = Path.cwd()
    return cwd if (cwd / "benchmarks" / "data").is_dir() else None


def shared_dir() -> Path | None:
    """``blender`` in the shared data folder (:func:`gpgpu_fx._paths.shared_data`), or None."""
    return shared_data("blender")


def data_dir() -> Path | None:
    """The committed renders, ``benchmarks/data/cycles`` of the checkout."""
    root = checkout()
    return root / "benchmarks" / "data" / "cycles" if root else None


def cache_dir() -> Path:
    """Where ``benchmarks/cycles_scenes.py`` renders by default: ``$GPGPU_FX_CYCLES_DIR`` or
    ``~/.cache/gpgpu_fx/cycles``."""
    return Path(os.environ.get(ENV) or Path.home() / ".cache" / "gpgpu_fx" / "cycles")


def find(*folders: str | os.PathLike) -> list[Path]:
    """Every Cycles G-buffer (``*.exr`` with a ``.json`` beside it) in ``folders`` (default:
    :func:`cache_dir`), sorted by name; folders that do not exist are skipped."""
    out = []
    for f in folders or (cache_dir(),):
        f = Path(f)
        if f.is_dir():
            out += [p for p in f.glob("*.exr") if p.with_suffix(".json").is_file()]
    return sorted(set(out), key=lambda p: (p.name, str(p)))


def default_folders() -> tuple[Path, ...]:
    """Where Cycles G-buffers are looked for: :func:`shared_dir`, :func:`data_dir` (when
    there is a checkout) and :func:`cache_dir`."""
    return tuple(p for p in (shared_dir(), data_dir(), cache_dir()) if p is not None)


def ceilings(path: str | os.PathLike | None = None) -> dict:
    """The screen-space ceilings ``benchmarks/ssao_ceiling.py --cycles`` measured, by scene
    name (the file's stem): ``{"correlation", "rmse", "best_thickness", "thickness":
    {T: {"correlation", "rmse"}}, ...}``, from ``path`` (default: the checkout's
    ``benchmarks/data/ceilings.json``); empty when the file is absent."""
    root = checkout()
    p = Path(path) if path else (root / "benchmarks" / "data" / "ceilings.json" if root else None)
    if p is None or not p.is_file():
        return {}
    return json.loads(p.read_text()).get("cycles", {})
