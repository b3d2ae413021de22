"""`gpgpu-fx ssao`: ambient occlusion from a G-buffer EXR.

A thin layer: it detects the G-buffer's channels, builds a :class:`~gpgpu_fx.Pipeline`
(depth -> positions -> normals -> SSAO -> composite as the file needs), and lets the
pipeline read only those channels and write the result with the source part's data and
display windows, view and metadata. The SSAO options come from the registered
``ssao`` effect's own parameters (their defaults and types), so a parameter added there
is reachable with ``--param NAME=VALUE`` without a change here.
"""

from __future__ import annotations

import argparse
import inspect
import typing

from ..common import _multiview, add_output, finite_float, nonnegative_int, positive_float, write_kwargs

POSITION_NAMES = ("ViewLayer.Position", "P", "position", "Position", "Pworld", "P_world")
NORMAL_NAMES = ("ViewLayer.Normal", "N", "normal", "Normal", "Nworld", "N_world")
DEPTH_NAMES = ("ViewLayer.Depth.Z", "ViewLayer.Depth", "Z", "depth", "Depth", "Z.Z")
COLOR_NAMES = ("ViewLayer.Combined", "RGBA", "R,G,B")

EPILOG = """examples:
  gpgpu-fx ssao shared_gbuffer.exr -o ao.exr                 # Blender: ViewLayer.* found
  gpgpu-fx ssao gbuf.exr -o ao.png --position P --normal N --depth Z --radius 0.5
  gpgpu-fx ssao beachball.exr -o ao.exr --fov 40             # depth only: P, N derived
  gpgpu-fx ssao beachball.exr -o ao.exr --fov 40 --view left # one view of a stereo file
  gpgpu-fx ssao shared_gbuffer.exr -o lit.exr --composite     # colour x AO
  gpgpu-fx ssao shared_gbuffer.exr -o copy.exr --add-channel  # AO added to a copy
  gpgpu-fx ssao shared_gbuffer.exr -o ao.exr --param bias=0.1     # any ssao() parameter

Channels are detected (Blender ViewLayer.Position/Normal/Depth, P/N/Z, position/normal/
depth); flags override. With a depth channel, P/N are taken as world-space (the
occlusion term only needs distances and angles); without one, as view-space (camera
looking down +z, y down; D3D, Unity, OpenGL and Blender axes are recognised). AO out:
1 = open, 0 = fully occluded, as Cycles', Arnold's and RenderMan's AO passes.
A stereo file (parts with a view, or a multiView layer) gives one AO part per view
unless --view picks one. The output keeps the source part's data and display windows,
view and metadata, and its pixel type (a half G-buffer gives half AO; -d changes it)."""

# CLI spellings and help of the ssao() parameters the command exposes by name; any other
# parameter of the registered effect is reachable with --param NAME=VALUE
OPTIONS = {
    "samples": ("--samples", "samples per pixel, 4..32 step 4"),
    "radius": ("--radius", "occlusion radius in world units, the AO ray length"),
    "blur": ("--blur", "depth-aware bilateral blur radius in pixels (0 = none)"),
    "half_res": ("--half-res", "compute at half resolution, upsample"),
    "quality": ("--quality", "auto: cheapest setting within --error-budget (overrides "
                "samples/blur/half-res)"),
    "error_budget": ("--error-budget", "RMSE budget of --quality auto"),
    "seed": ("--seed", "noise pattern seed"),
}
TYPES = {"radius": positive_float, "error_budget": positive_float}


def _spec():
    from gpgpu_fx import registry

    return registry.get("ssao")


def _add_param_options(p: argparse.ArgumentParser) -> None:
    spec = _spec()
    for name, (flag, text) in OPTIONS.items():
        prm = spec.params.get(name)
        if prm is None:
            continue  # the effect no longer has it
        default = prm.default
        tp = spec.param_type(name)
        dflt = "" if default in (None, inspect.Parameter.empty) else f" (default {default})"
        if tp is bool:
            p.add_argument(flag, dest=name, action="store_true", default=None, help=text)
            continue
        kind = {}
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        lits = [a for a in args if typing.get_origin(a) is typing.Literal] or (
            [tp] if typing.get_origin(tp) is typing.Literal else [])
        if lits:
            kind["choices"] = [c for lit in lits for c in typing.get_args(lit)]
        elif name in TYPES:
            kind["type"] = TYPES[name]
        elif tp is int or int in args:
            kind["type"] = nonnegative_int
        elif tp is float or float in args:
            kind["type"] = finite_float
        p.add_argument(flag, dest=name, default=None, help=text + dflt, **kind)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ssao", help="screen-space ambient occlusion of a G-buffer EXR",
                       description="Ambient occlusion from position/normal (or depth) channels: "
                       "GTAO-style horizon slices (Jimenez et al. 2016) whose samples are occluders "
                       "of estimated thickness, united in a visibility bitmask; calibrated against "
                       "ray-traced AO with ray length --radius.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="GBUFFER", help="G-buffer image (multi-part EXR is fine)")
    add_output(p, help="output image: AO as one channel, the composite with --composite, or "
               "a copy of the input with an AO channel with --add-channel")
    p.add_argument("--position", metavar="CH", help="position channels/layer (default: detected)")
    p.add_argument("--normal", metavar="CH", help="normal channels/layer (default: detected; "
                   "derived from positions when absent)")
    p.add_argument("--depth", metavar="CH", help="planar view-depth channel, one channel "
                   "(default: detected); 'none' treats P/N as view-space")
    p.add_argument("--fov", type=positive_float, default=None, metavar="DEG",
                   help="vertical field of view in degrees (default: derived from the buffer; "
                   "needed for depth-only files, where it defaults to 45)")
    p.add_argument("--view", metavar="NAME", default=None,
                   help="stereo view to use (left, right); default: every view, one AO part each")
    _add_param_options(p)
    p.add_argument("--param", dest="params", action="append", default=[], metavar="NAME=VALUE",
                   help="any other ssao() parameter, value parsed as TOML (repeatable)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--composite", action="store_true",
                   help="write colour x AO (colour: ViewLayer.Combined or RGBA)")
    g.add_argument("--add-channel", action="store_true",
                   help="write a copy of the input EXR with AO added (all parts and channels kept)")
    p.set_defaults(func=run)


# -- channel detection ------------------------------------------------------------------

def _find(parts, names, prefix: str = ""):
    """(selector, part index) of the first of ``names`` that ``parts`` hold (a channel or
    a layer prefix; ``prefix`` is a single-part stereo file's view layer)."""
    for n in names:
        want = [prefix + c for c in n.split(",")]
        for p in parts:
            chans = p.channels
            if "," in n:
                if all(c in chans for c in want):
                    return ",".join(want), p.index
            elif want[0] in chans or any(c.startswith(want[0] + ".") for c in chans):
                return want[0], p.index
            elif p.name and f"{p.name}.{want[0]}" in chans:
                return want[0], p.index
    return None, None


def _views(info, args):
    """[(view or None, parts to search, channel prefix)] to compute AO for."""
    from gpgpu_fx.errors import UsageError

    part_views = list(dict.fromkeys(p.view for p in info.parts if p.view))
    if part_views:
        views = part_views
        pick = [(v, [p for p in info.parts if p.view == v] + [p for p in info.parts if not p.view], "")
                for v in views]
    else:
        views = list(_multiview(info.path))  # a one-string multiView names no views
        pick = [(v, info.parts, "" if i == 0 else f"{v}.") for i, v in enumerate(views)]
    if args.view is not None:
        if args.view not in views:
            raise UsageError(f"{info.path} has no view {args.view!r}; "
                             + (f"views: {', '.join(views)}" if views else "it is not a multi-view file"))
        return [x for x in pick if x[0] == args.view]
    explicit = args.position or args.normal or (args.depth and args.depth.lower() != "none")
    if not pick or explicit:
        return [(None, info.parts, "")]
    return pick


def _one_channel(path, sel: str, part, flag: str) -> None:
    from gpgpu_fx.errors import UsageError
    from gpgpu_fx.io import resolve_channels

    _, names = resolve_channels(path, sel, part)
    if len(names) != 1:
        raise UsageError(f"{flag} must name one channel; {sel!r} in {path} is {len(names)} "
                         f"({', '.join(names)}); give one, e.g. {names[-1]}")


# -- the pipeline ------------------------------------------------------------------------

def _ssao_params(args) -> dict:
    from gpgpu_fx.errors import UsageError
    from gpgpu_fx.pipeline.graph import parse_value

    spec = _spec()
    out = {}
    for name in OPTIONS:
        v = getattr(args, name, None)
        if v is not None:
            out[name] = v
    for item in args.params:
        k, sep, text = item.partition("=")
        k = k.strip()
        if not sep or not k:
            raise UsageError(f"--param needs NAME=VALUE, got {item!r}")
        if k in spec.image_params or k in ("fov_y", "device"):
            raise UsageError(f"--param {k}: set it with its own flag or channel option")
        out[k] = parse_value(text.strip())
    for k, v in out.items():
        out[k] = spec.check_param(k, v, "ssao")
    return out


def build(args, info, view, parts, prefix):
    """The pipeline computing AO (and the composite) for one view of ``info``'s file."""
    from gpgpu_fx import Pipeline
    from gpgpu_fx.errors import ChannelError

    path = info.path
    chans = [c for p in parts for c in p.channels]
    if args.position:
        pos, pos_part = args.position, None
    else:
        pos, pos_part = _find(parts, POSITION_NAMES, prefix)
    if args.normal:
        nrm, nrm_part = args.normal, None
    else:
        nrm, nrm_part = _find(parts, NORMAL_NAMES, prefix)
    if (args.depth or "").lower() == "none":
        dep, dep_part = None, None
    elif args.depth:
        dep, dep_part = args.depth, None
    else:
        dep, dep_part = _find(parts, DEPTH_NAMES, prefix)
    if pos is None and dep is None:
        raise ChannelError(f"{path}: no position or depth channels found (looked for "
                           f"{', '.join(POSITION_NAMES + DEPTH_NAMES)}); the file has: "
                           f"{', '.join(chans)}; name them with --position/--depth")
    if dep is not None:
        _one_channel(path, dep, dep_part, "--depth")
    prm = _ssao_params(args)
    fov = args.fov
    p = Pipeline("ssao" if view is None else f"ssao_{view}")
    if pos is None:  # depth only: view-space positions and normals from it
        fov = fov or 45.0
        p.input("depth", channels=dep, part=dep_part)
        p.node("pos", "position_from_depth", depth="depth", fov_y=fov)
        p.node("nrm", "normals_from_position", position="pos")
        p.node("ao", "ssao", position="pos", normal="nrm", fov_y=fov, **prm)
    else:
        p.input("position", channels=pos, part=pos_part)
        if nrm is None:
            if dep is not None:
                raise ChannelError(f"{path}: no normal channels found; name them with --normal")
            p.node("nrm", "normals_from_position", position="position")
            nref = "nrm"
        else:
            p.input("normal", channels=nrm, part=nrm_part)
            nref = "normal"
        extra = {}
        if dep is not None:
            p.input("depth", channels=dep, part=dep_part)
            extra["depth"] = "depth"
        p.node("ao", "ssao", position="position", normal=nref, fov_y=fov, **extra, **prm)
    if args.composite:
        col, col_part = _find(parts, COLOR_NAMES, prefix)
        if col is None:
            raise ChannelError(f"{path}: --composite needs colour channels (ViewLayer.Combined "
                               f"or R,G,B); the file has: {', '.join(chans)}")
        p.input("color", channels=col, part=col_part)
        p.node("lit", "composite_ao", color="color", ao="ao")
        p.output("lit")
    else:
        p.output("ao", channels="Y")
    return p


def _check_positions(pipe, path) -> None:
    from gpgpu_fx.errors import UsageError
    from gpgpu_fx.io import resolve_channels

    d = pipe.inputs.get("position")
    if d is not None:
        _, names = resolve_channels(path, d.channels, d.part)
        if len(names) < 3:
            raise UsageError(f"{path}: position channels {d.channels!r} are {len(names)} "
                             f"({', '.join(names)}), need 3")


def run(args: argparse.Namespace) -> int:
    from gpgpu_fx.errors import UsageError
    from gpgpu_fx.io import image_info, write_image, write_parts

    info = image_info(args.input)
    views = _views(info, args)
    pipes = [(v, build(args, info, v, parts, prefix)) for v, parts, prefix in views]
    for _, pipe in pipes:
        _check_positions(pipe, args.input)
    results = []
    for v, pipe in pipes:
        (img,) = pipe.images_from_files([args.input], args.output).values()
        results.append((v, img))
    if args.add_channel:
        _add_channel(args, info, results)
        return 0
    if len(results) == 1:
        write_image(args.output, results[0][1], **write_kwargs(args))
        return 0
    if not args.output.lower().endswith(".exr"):
        raise UsageError(f"{args.input} holds views {', '.join(v for v, _ in results)}: one AO "
                         "part each needs an .exr output, or pick a view with --view")
    parts = []
    for v, img in results:
        m = img.meta
        m.part = f"{'lit' if args.composite else 'ao'}_{v}"
        m.attributes["view"] = ("string", v)
        m.attributes.pop("multiView", None)
        parts.append(img)
    write_parts(args.output, parts, **write_kwargs(args))
    return 0


def _add_channel(args, info, results) -> None:
    """A copy of the input with AO added: a channel of a single-part file, else a part
    (per view) with the windows of the part the AO was computed from."""
    import numpy as np

    from gpgpu_fx.errors import UsageError
    from gpgpu_fx.io import Image, read_parts, write_image, write_parts

    parts = read_parts(args.input)
    if len(parts) == 1:  # a channel per view: AO, then VIEW.AO for a stereo file's other views
        p0 = parts[0]
        arr = np.asarray(p0)
        arr = arr[..., None] if arr.ndim == 2 else arr
        aos = [np.asarray(img) for _, img in results]
        for ao in aos:
            if ao.shape != arr.shape[:2]:
                raise UsageError(f"{args.input}: AO is {ao.shape[1]}x{ao.shape[0]}, the image "
                                 f"{arr.shape[1]}x{arr.shape[0]}")
        names = list(p0.meta.channels) + [("AO" if i == 0 else f"{v}.AO") for i, (v, _) in enumerate(results)]
        dt = np.result_type(arr.dtype, *[a.dtype for a in aos]) if arr.dtype.kind == "f" else np.float32
        merged = np.concatenate([arr.astype(dt)] + [a[..., None].astype(dt) for a in aos], axis=2)
        write_image(args.output, Image(merged, p0.meta.with_channels(names)), **write_kwargs(args))
        return
    extra = []
    for v, img in results:
        m = img.meta
        src = parts[m.part_index].meta.part if m.part_index < len(parts) else None
        layer = src.split(".")[0] if src and "." in src else None
        m.part = (f"{layer}.SSAO" if layer else "SSAO") + (f"_{v}" if v else "")
        m.channels = [f"{layer}.SSAO.Y"] if layer else ["AO.Y"]
        if v:
            m.attributes["view"] = ("string", v)
        extra.append(Image(np.asarray(img), m))
    write_parts(args.output, list(parts) + extra, **write_kwargs(args))
