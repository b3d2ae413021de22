"""A seeded, bounded parameter fuzz over every command and public function.

Each target starts from a valid call and changes one or two parameters to values a
careless user gives (negative, zero, huge, nan, inf, the wrong type, an empty or
oddly shaped array, a bogus choice). What must hold, for every call:

- no traceback and no untyped exception: a call returns, or raises a
  :class:`~gpgpu_fx.errors.GpgpuFxError` with a one-line message (the CLI: exits 0, 1 or
  2 with one line on stderr, never the "set GPGPU_FX_DEBUG=1" fallback for unexpected
  errors);
- no non-finite output from finite inputs (every array given is finite and every float
  parameter finite);
- exit status 2 for every usage error: a changed parameter never ends in exit 1.

The same seed gives the same cases every run; the counts are bounded so the whole fuzz
takes seconds. Findings in modules owned by the noise work (``noise``, ``perlin``,
``DynamicNoise``, ``improved_noise``, the cellular point functions) are reported as
expected failures until it lands. A channel, part or view name the file lacks is the
file's answer (exit 1, the message lists what it has), not a usage error.
"""

from __future__ import annotations

import contextlib
import io
import math
import random
from pathlib import Path

import numpy as np
import pytest

import gpgpu_fx
from gpgpu_fx import registry
from gpgpu_fx.errors import GpgpuFxError
from gpgpu_fx.image import DeviceImage
from gpgpu_fx.pipeline.testdata import CHANNELS, gbuffer
from tests.conftest import ROOT

SEED = 18
CALLS = 40  # per library target
RUNS = 30   # per command
NOISE_OWNED = {"perlin", "dynamic_noise", "DynamicNoise", "improved_noise", "improved_noise_slice", "noise",
               "cellular_points", "cellular_at"}  # effects/noise.py, effects/cellular.py: the noise work
# options that name what a file holds: a name it lacks is the file's answer (a ChannelError,
# exit 1, listing what it has), not a bad parameter value
SELECTORS = {"--channels", "--part", "--view", "--position", "--normal", "--depth", "--depth-channel",
             "--frames"}  # --frames: frames the sequence lacks fail to read (exit 1)

INTS = [0, 1, -1, 3, 7, 2**31, -(2**31) - 1, 2**63, 10**20]
FLOATS = [0.0, -1.0, 0.5, 2.5, 1e-30, -1e-30, 1e30, -1e30, math.nan, math.inf, -math.inf]
JUNK = ["bogus", "", None, [], (1, 2, 3), {"a": 1}, 1.5, -3, True]


def _finite_value(v) -> bool:
    if isinstance(v, float):
        return math.isfinite(v)
    if isinstance(v, (list, tuple)):
        return all(_finite_value(x) for x in v)
    if isinstance(v, np.ndarray) and v.dtype.kind in "fc":
        return bool(np.isfinite(v).all())
    return True


def _arrays_of(res):
    if isinstance(res, tuple):
        for r in res:
            yield from _arrays_of(r)
    elif isinstance(res, DeviceImage):
        yield np.asarray(res)
    elif isinstance(res, np.ndarray):
        yield res


def _pool(tp):
    """Values to try for a parameter of annotation ``tp``."""
    import typing

    args = typing.get_args(tp)
    origin = typing.get_origin(tp)
    vals: list = []
    if origin is typing.Literal:
        vals += list(args) + ["bogus", ""]
    elif tp is bool:
        vals += [True, False, 1, "yes"]
    elif tp is int:
        vals += INTS
    elif tp is float:
        vals += FLOATS
    elif tp is str:
        vals += ["", "x"]
    elif args:
        for a in args:
            if a is not type(None) and a is not Ellipsis:
                vals += _pool(a)
        if type(None) in args:
            vals.append(None)
        if origin in (tuple, list):
            vals += [(), (0, 0), (1, 1), (-1, 4), (3.5, 2), (8, 8), (1e30, 0.0), (math.nan, 0.0)]
    else:
        vals += [0, 1, -1, 8, (8, 8), (0, 4)]
    return vals + JUNK


# -- inputs ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def scene():
    g = gbuffer(24, 32, 1)
    return {"color": g[..., :4].copy(), "position": g[..., 4:7].copy(), "normal": g[..., 7:10].copy(),
            "depth": g[..., 10].copy()}


def _image_pool(scene, name: str):
    good = {"color": scene["color"], "image": scene["color"][..., :3], "position": scene["position"],
            "normal": scene["normal"], "depth": scene["depth"], "back_position": scene["position"],
            "ao": np.full(scene["depth"].shape, 0.5, np.float32)}[name]
    return [good, good.astype(np.float16), (np.clip(good, 0, 1) * 255).astype(np.uint8),
            good.astype(np.float64), good[:0], good.reshape(-1), good[None], np.zeros((24, 32, 5), np.float32),
            good.astype(np.int64), good > 0, good[:12], "x", None, [[1, 2], [3, 4]],
            DeviceImage.from_numpy(np.ascontiguousarray(good))]


def _effect_targets():
    return sorted(registry.all_effects())


def _run_calls(name, fn, base: dict, pools: dict, rng: random.Random, n: int = CALLS) -> list[str]:
    """Call ``fn(**base)`` with one or two parameters changed, ``n`` times; the findings."""
    findings = []
    keys = list(pools)
    for i in range(n):
        kw = dict(base)
        for k in rng.sample(keys, min(len(keys), 1 + (i % 2))):
            kw[k] = rng.choice(pools[k])
        finite_in = all(_finite_value(v) for v in kw.values()) and not any(
            isinstance(v, np.ndarray) and v.dtype.kind not in "fiu" for v in kw.values())
        desc = f"{name}({', '.join(f'{k}={_short(v)}' for k, v in kw.items() if k not in base or kw[k] is not base[k])})"
        try:
            res = fn(**kw)
        except GpgpuFxError as exc:
            if "\n" in str(exc).strip():
                findings.append(f"{desc}: multi-line message {str(exc)!r}")
            continue
        except Exception as exc:  # noqa: BLE001 - the fuzz's finding
            findings.append(f"{desc}: untyped {type(exc).__name__}: {str(exc)[:120]}")
            continue
        if finite_in:
            for a in _arrays_of(res):
                if a.dtype.kind == "f" and a.size and not np.isfinite(a).all():
                    findings.append(f"{desc}: non-finite output from finite input "
                                    f"({int((~np.isfinite(a)).sum())} of {a.size} values)")
                    break
    return findings


def _short(v) -> str:
    if isinstance(v, np.ndarray):
        return f"array{v.shape}:{v.dtype}"
    if isinstance(v, DeviceImage):
        return f"DeviceImage{v.shape}:{v.dtype}"
    return repr(v)[:40]


def _report(name: str, findings: list[str]) -> None:
    if findings:
        text = f"{len(findings)} finding(s) for {name}:\n" + "\n".join(findings[:12])
        if name in NOISE_OWNED:
            pytest.xfail("noise work (#18 item 4, the noise developer's): " + text)
        pytest.fail(text)


@pytest.mark.parametrize("name", _effect_targets())
def test_fuzz_registered_effect(name, scene):
    """Every registered effect: image inputs and every parameter from its signature."""
    spec = registry.get(name)
    rng = random.Random(f"{SEED}-{name}")
    base: dict = {}
    pools: dict = {}
    for k in spec.inputs:
        base[k] = _image_pool(scene, k)[0]
    for k in spec.image_params:
        pools[k] = _image_pool(scene, k)
    shape_like = {"shape": [(16, 24), (1, 1), (0, 4), (-2, 4), (4,), 8, "x", (16.5, 8)]}
    for k, prm in spec.params.items():
        if k in ("to_device",):
            pools[k] = [True, False]
            continue
        if k == "shape":
            base[k] = (16, 24)
            pools[k] = shape_like["shape"]
        elif prm.default is prm.empty:
            base[k] = {"scale": 8.0}.get(k, 8)
        pools.setdefault(k, _pool(spec.param_type(k)))
    if name == "ssao":
        base["samples"] = 8
    _report(name, _run_calls(name, spec.func, base, pools, rng))


def _other_targets(tmp_path_factory):
    from gpgpu_fx import io as gio
    from gpgpu_fx.effects import noise as N

    d = tmp_path_factory.mktemp("fuzzfiles")
    gio.write_image(d / "a.exr", np.ones((6, 8, 3), np.float16))
    (d / "bad.exr").write_bytes(b"\x76\x2f\x31\x01" + b"\0" * 40)
    pts = np.random.default_rng(0).random((50, 3)).astype(np.float32)
    img = np.random.default_rng(1).random((8, 8, 3)).astype(np.float32)
    return {
        "bounds": (gpgpu_fx.bounds, {"points": pts},
                   {"points": [pts, pts[:0], pts[:, :0], pts.astype(np.float64), pts.astype(np.int32),
                               pts.reshape(-1), pts[None], np.zeros((3, 20), np.float32), "x", None],
                    "return_nan_count": [True, False, 1, "x"]}),
        "minmax": (gpgpu_fx.minmax, {"img": img},
                   {"img": [img, img[:0], img.astype(np.float16), img.reshape(-1), img[None], "x", None],
                    "return_nan_count": [True, False]}),
        "improved_noise": (gpgpu_fx.improved_noise, {"x": 0.5, "y": 0.25, "z": 0.75},
                           {"x": FLOATS + [2.0**62, 2.0**63, np.arange(4.0), "x"], "y": FLOATS,
                            "z": FLOATS, "precision": ["auto", "float", "double", "bogus"]}),
        "improved_noise_slice": (gpgpu_fx.improved_noise_slice, {"shape": (8, 8), "scale": 4.0, "z": 0.5},
                                 {"shape": [(8, 8), (0, 8), (-1, 3), "x"], "scale": FLOATS, "z": FLOATS,
                                  "offset": [(0.0, 0.0), (1e30, 0.0), (math.nan, 1.0), "x"]}),
        "DynamicNoise": (lambda **kw: N.DynamicNoise(**kw).step(2).image(), {"shape": (8, 8), "scale": 4.0},
                         {"shape": [(8, 8), (0, 8), (-1, 3), "x"], "scale": FLOATS, "seed": INTS,
                          "octaves": INTS, "lacunarity": FLOATS, "gain": FLOATS}),
        "cellular_points": (gpgpu_fx.cellular_points, {"cells": 4},
                            {"cells": [4, 0, -1, (3, 2), (0, 4), 2**20, "x"], "jitter": FLOATS, "seed": INTS}),
        "cellular_at": (gpgpu_fx.cellular_at, {"samples": pts[:, :2]},
                        {"samples": [pts[:, :2], pts[:0, :2], pts, pts[:, :2] * 1e30, "x"],
                         "cells": [4, 0, -3, (2, 2), "x"], "jitter": FLOATS, "seed": INTS,
                         "search": ["exact", "3x3", "5x5", "brute", "bogus"],
                         "feature": ["f1", "f2", "f2-f1", "x"], "metric": ["euclidean", "manhattan", "x"]}),
        "read_image": (gpgpu_fx.read_image, {"path": d / "a.exr"},
                       {"path": [d / "a.exr", d / "bad.exr", d / "missing.exr", d, "", str(d / "a.exr") + "\0"],
                        "channels": [None, "R", "R,G", "Q", "", ",", ["R", 3], 5],
                        "part": [None, 0, 1, -1, "nope", "0", 1.5], "dtype": [None, np.float32, np.uint8, "half", "x"]}),
        "write_image": (lambda **kw: gpgpu_fx.write_image(**kw), {"path": d / "o.exr", "img": img},
                        {"path": [d / "o.exr", d / "o.png", d / "o.jpg", d / "o.nosuchext", d, d / "x" / "y.tif"],
                         "img": [img, img.astype(np.float64), (img * 255).astype(np.int64), img > 0.5, img[:0],
                                 img.reshape(-1), img[None], np.zeros((4, 4, 7), np.float32), "x",
                                 img.astype(np.complex64)],
                         "channels": [None, "R,G,B", "R", ["A", "B"], "", 5],
                         "dtype": [None, "half", "float", "uint8", "uint16", "x", np.float32],
                         "compression": [None, "zip", "dwaa", "bogus", "zip:4", 5]}),
        "Pipeline.from_dict": (lambda **kw: gpgpu_fx.Pipeline.from_dict(kw["data"]).plan(),
                               {"data": {"inputs": {"a": {}}, "nodes": {"g": {"effect": "grayscale",
                                         "inputs": {"image": "a"}}}, "outputs": [{"source": "g"}]}},
                               {"data": [{"nodes": 5}, {"inputs": []}, {"outputs": "x"}, [], "x",
                                         {"inputs": {"a": {"channels": 5}}, "outputs": [{"source": "a"}]},
                                         {"inputs": {"a": {"part": [1]}}, "outputs": [{"source": "a"}]},
                                         {"inputs": {"a": {}}, "outputs": [{"source": 5}]},
                                         {"inputs": {"a": {}}, "outputs": [{"source": "a", "file": "{out.__class__}"}]},
                                         {"inputs": {"a": {}}, "outputs": [{"source": "a", "channels": 5}]},
                                         {"inputs": {"a": {}}, "nodes": {"n": {"effect": 5}}, "outputs": [{"source": "n"}]},
                                         {"inputs": {"a": {}}, "nodes": {"n": {"effect": "mlaa", "inputs": {"image": "a"},
                                          "params": {"max_search": 1e20}}}, "outputs": [{"source": "n"}]},
                                         {"write": {"dtype": "x"}, "inputs": {"a": {}}, "outputs": [{"source": "a"}]}]}),
    }


@pytest.fixture(scope="module")
def other(tmp_path_factory):
    return _other_targets(tmp_path_factory)


@pytest.mark.parametrize("name", ["bounds", "minmax", "improved_noise", "improved_noise_slice", "DynamicNoise",
                                  "cellular_points", "cellular_at", "read_image", "write_image",
                                  "Pipeline.from_dict"])
def test_fuzz_public_function(name, other):
    fn, base, pools = other[name]
    _report(name, _run_calls(name, fn, base, pools, random.Random(f"{SEED}-{name}")))


# -- commands ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from gpgpu_fx import io as gio

    d = tmp_path_factory.mktemp("fuzzcli")
    g = gbuffer(24, 32, 1)
    gio.write_image(d / "g.exr", g, channels=CHANNELS)
    gio.write_image(d / "g.0001.exr", g, channels=CHANNELS)
    gio.write_image(d / "c.png", (np.clip(g[..., :3], 0, 1) * 255).astype(np.uint8))
    gio.write_image(d / "h.exr", g[..., :4].astype(np.float16))
    np.save(d / "p.npy", g[..., 4:7].reshape(-1, 3))
    (d / "m.ply").write_text("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                             "property float z\nend_header\n0 0 0\n1 2 3\n")
    return d


def _commands(files: Path, out: Path) -> dict[str, list[str]]:
    pipe = str(ROOT / "samples" / "pipelines" / "grayscale_mlaa.toml")
    ssao = str(ROOT / "samples" / "pipelines" / "ssao_composite_mlaa.toml")
    return {
        "grayscale": ["grayscale", str(files / "c.png"), "-o", str(out / "o.png")],
        "mlaa": ["mlaa", str(files / "h.exr"), "-o", str(out / "o.exr")],
        "ssao": ["ssao", str(files / "g.exr"), "-o", str(out / "o.exr"), "--samples", "8"],
        "noise": ["noise", "-o", str(out / "o.exr"), "--size", "16x16"],
        "cellular": ["cellular", "-o", str(out / "o.exr"), "--size", "16x16"],
        "bounds": ["bounds", str(files / "p.npy")],
        "info": ["info", str(files / "g.exr")],
        "run": ["run", pipe, str(files / "c.png"), "-o", str(out / "o.png")],
        "batch": ["batch", ssao, str(files / "g.#.exr"), "-o", str(out / "b.#.exr"), "--frames", "1",
                  "--no-progress"],
        "devices": ["devices"],
        "bench": ["bench", "grayscale", "--size", "32x32", "--repeat", "1"],
    }


STR_VALUES = ["-1", "0", "1", "nan", "inf", "-inf", "1e30", "99999999999", "1.5", "", "x", "-5", "1e-30",
              "3x3", "0x0", "1-3", "P.X", "none", "[1, 2]"]
SKIP_OPTIONS = {"-h", "--help", "--version", "-o", "--output", "--scheduler", "--json", "--chart", "--all",
                "--list", "--dynamic", "--device"}


# bounded values where a valid one means real work (a bench of 10^11 repeats is valid)
BOUNDED = {"--repeat": ["1", "0", "-1", "x", "1.5"], "--size": ["32x32", "0x0", "x", "-1", "3x3", "1e30"],
           "--in-flight": ["1", "0", "-1", "x"], "--readers": ["1", "0", "x"], "--writers": ["1", "0", "x"],
           "--workers": ["1", "0", "-1", "x"]}


def _options(command: str):
    from gpgpu_fx.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    p = sub.choices[command]
    out = []
    for a in p._actions:
        if not a.option_strings or set(a.option_strings) & SKIP_OPTIONS:
            continue
        flag = max(a.option_strings, key=len)
        if a.nargs == 0:
            out.append((flag, None, [None]))
        else:
            out.append((flag, a, BOUNDED.get(flag) or list(a.choices or []) + STR_VALUES))
    return out


def _main(argv: list[str]) -> tuple[int, str]:
    from gpgpu_fx.cli.main import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's usage errors
            code = exc.code if isinstance(exc.code, int) else 2
    return code, err.getvalue()


@pytest.mark.parametrize("command", ["grayscale", "mlaa", "ssao", "noise", "cellular", "bounds", "info",
                                     "run", "batch", "devices", "bench"])
def test_fuzz_command(command, files, tmp_path):
    """Each command's options, one or two changed from a valid call: exit 0, 1 (an I/O
    problem, not a parameter) or 2, one line, no traceback, finite float output."""
    rng = random.Random(f"{SEED}-cli-{command}")
    base = _commands(files, tmp_path)[command]
    code, err = _main(base)
    assert code == 0, f"the valid call fails: {base}: {err}"
    opts = _options(command)
    findings = []
    for i in range(RUNS if opts else 0):
        argv = list(base)
        changed = []
        for flag, action, values in rng.sample(opts, min(len(opts), 1 + i % 2)):
            if action is None:
                argv.append(flag)
                changed.append(flag)
            else:
                v = rng.choice(values)
                argv += [f"{flag}={v}"]
                changed.append(f"{flag}={v}")
        for out in tmp_path.glob("o.*"):
            out.unlink()
        code, err = _main(argv)
        lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("note:")]
        desc = f"gpgpu-fx {command} ... {' '.join(changed)}"
        if "Traceback" in err:
            findings.append(f"{desc}: traceback")
        elif "GPGPU_FX_DEBUG" in err:
            findings.append(f"{desc}: untyped exception: {lines[-1] if lines else err}")
        elif code not in (0, 1, 2):
            findings.append(f"{desc}: exit {code}")
        elif code and len(lines) != 1:
            findings.append(f"{desc}: {len(lines)} lines on stderr: {err!r}")
        elif code == 1 and not any(c.split("=")[0] in SELECTORS for c in changed):
            findings.append(f"{desc}: exit 1 for a parameter (usage errors exit 2): {lines[0]}")
        elif code == 0:
            for out in tmp_path.glob("o.exr"):
                a = np.asarray(gpgpu_fx.read_image(out), np.float32)
                if not np.isfinite(a).all() and all(_finite_text(c) for c in changed):
                    findings.append(f"{desc}: non-finite output ({int((~np.isfinite(a)).sum())} values)")
    _report(command, findings)


def _finite_text(change: str) -> bool:
    v = change.partition("=")[2].lower()
    return not any(t in v for t in ("nan", "inf"))
