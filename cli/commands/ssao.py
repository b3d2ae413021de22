"""`gpgpu-fx ssao`: ambient occlusion from a G-buffer EXR."""

from __future__ import annotations

import argparse

from ..common import add_output

POSITION_NAMES = ("ViewLayer.Position", "P", "position", "Position", "Pworld", "P_world")
NORMAL_NAMES = ("ViewLayer.Normal", "N", "normal", "Normal", "Nworld", "N_world")
DEPTH_NAMES = ("ViewLayer.Depth.Z", "ViewLayer.Depth", "Z", "depth", "Depth", "Z.Z")
COLOR_NAMES = ("ViewLayer.Combined", "RGBA", "R,G,B")

EPILOG = """examples:
  gpgpu-fx ssao shared_gbuffer.exr -o ao.exr                 # Blender: ViewLayer.* found
  gpgpu-fx ssao gbuf.exr -o ao.png --position P --normal N --depth Z --radius 0.5
  gpgpu-fx ssao beachball.exr -o ao.exr --fov 40             # depth only: P, N derived
  gpgpu-fx ssao shared_gbuffer.exr -o lit.exr --composite     # colour x AO
  gpgpu-fx ssao shared_gbuffer.exr -o copy.exr --add-channel  # AO added to a copy

Channels are detected (Blender ViewLayer.Position/Normal/Depth, P/N/Z, position/normal/
depth); flags override. With a depth channel, P/N are taken as world-space (the
occlusion term only needs distances and angles); without one, as view-space (camera
looking down +z, y down; D3D, Unity, OpenGL and Blender axes are recognised). AO out: 1 = open, 0 = fully occluded, as Cycles', Arnold's and
RenderMan's AO passes (the first release wrote occlusion, 0 = open)."""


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
    p.add_argument("--depth", metavar="CH", help="planar view-depth channel (default: detected); "
                   "'none' treats P/N as view-space")
    p.add_argument("--samples", type=int, default=16, help="samples per pixel, 4..32 step 4 (default 16)")
    p.add_argument("--radius", type=float, default=1.0,
                   help="occlusion radius in world units, the AO ray length (default 1.0)")
    p.add_argument("--fov", type=float, default=None, metavar="DEG",
                   help="vertical field of view in degrees (default: derived from the buffer; "
                   "needed for depth-only files, where it defaults to 45)")
    p.add_argument("--blur", type=int, default=2, metavar="PX",
                   help="depth-aware bilateral blur radius in pixels (default 2; 0 = none)")
    p.add_argument("--half-res", action="store_true", help="compute at half resolution, upsample")
    p.add_argument("--quality", choices=["auto"], default=None,
                   help="auto: cheapest setting within --error-budget (overrides samples/blur/half-res)")
    p.add_argument("--error-budget", type=float, default=0.03, help="RMSE budget of --quality auto (0.03)")
    p.add_argument("--seed", type=int, default=0, help="random-texture seed (default 0)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--composite", action="store_true",
                   help="write colour x AO (colour: ViewLayer.Combined or RGBA)")
    g.add_argument("--add-channel", action="store_true",
                   help="write a copy of the input EXR with AO added (all parts and channels kept)")
    p.set_defaults(func=run)


def _find(info, names):
    chans = info.all_channels()
    for n in names:
        if "," in n:
            if all(c in chans for c in n.split(",")):
                return n
        elif n in chans or any(c.startswith(n + ".") for c in chans):
            return n
    return None


def run(args: argparse.Namespace) -> int:
    import numpy as np

    import gpgpu_fx
    from gpgpu_fx.errors import ChannelError, UsageError
    from gpgpu_fx.io import Image, ImageMeta, image_info, read_image, read_parts, write_image, write_parts

    info = image_info(args.input)
    pos_ch = args.position or _find(info, POSITION_NAMES)
    nrm_ch = args.normal or _find(info, NORMAL_NAMES)
    depth_ch = None if (args.depth or "").lower() == "none" else (args.depth or _find(info, DEPTH_NAMES))
    if pos_ch is None and depth_ch is None:
        raise ChannelError(f"{args.input}: no position or depth channels found (looked for "
                           f"{', '.join(POSITION_NAMES + DEPTH_NAMES)}); the file has: "
                           f"{', '.join(info.all_channels())}; name them with --position/--depth")
    depth = None
    if depth_ch is not None:
        depth = np.asarray(read_image(args.input, depth_ch), np.float32)
        if depth.ndim == 3:
            depth = depth[..., 0]
    kw = dict(samples=args.samples, radius=args.radius, blur=args.blur, half_res=args.half_res,
              seed=args.seed, quality=args.quality, error_budget=args.error_budget)
    if pos_ch is None:  # depth only: view-space positions and normals from it
        pos = gpgpu_fx.position_from_depth(depth, fov_y=args.fov or 45.0)
        nrm = gpgpu_fx.normals_from_position(pos)
        ao = gpgpu_fx.ssao(pos, nrm, fov_y=args.fov or 45.0, **kw)
    else:
        pos = np.asarray(read_image(args.input, pos_ch), np.float32)
        if pos.ndim != 3 or pos.shape[2] < 3:
            raise UsageError(f"{args.input}: position channels {pos_ch!r} give {pos.shape}, need 3")
        if nrm_ch is None:
            if depth is not None:
                raise ChannelError(f"{args.input}: no normal channels found; name them with --normal")
            nrm = gpgpu_fx.normals_from_position(pos[..., :3])
        else:
            nrm = np.asarray(read_image(args.input, nrm_ch), np.float32)
        ao = gpgpu_fx.ssao(pos[..., :3], nrm[..., :3], depth=depth, fov_y=args.fov, **kw)

    if args.composite:
        col_ch = _find(info, COLOR_NAMES)
        if col_ch is None:
            raise ChannelError(f"{args.input}: --composite needs colour channels "
                               f"(ViewLayer.Combined or R,G,B); the file has: {', '.join(info.all_channels())}")
        col = read_image(args.input, col_ch)
        out = gpgpu_fx.composite_ao(np.asarray(col), ao)
        names = ["R", "G", "B", "A"][: out.shape[2]] if out.ndim == 3 else ["Y"]
        write_image(args.output, out, channels=names)
    elif args.add_channel:
        parts = read_parts(args.input)
        if len(parts) == 1:
            p0 = parts[0]
            arr = np.asarray(p0)
            arr = arr[..., None] if arr.ndim == 2 else arr
            merged = np.concatenate([arr.astype(np.float32), ao[..., None]], axis=2)
            meta = p0.meta.with_channels(list(p0.meta.channels) + ["AO"])
            write_image(args.output, merged, meta=meta)
        else:
            m0 = parts[0].meta
            meta = ImageMeta(channels=["AO.Y"] if not m0.part or "." not in m0.part else
                             [m0.part.split(".")[0] + ".SSAO.Y"],
                             part=(m0.part.split(".")[0] + ".SSAO") if m0.part and "." in m0.part else "SSAO",
                             data_window=m0.data_window, display_window=m0.display_window)
            write_parts(args.output, list(parts) + [Image(ao, meta)])
    else:
        write_image(args.output, ao, channels=["Y"])
    return 0
