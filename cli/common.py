"""Helpers shared by the subcommands: reading inputs (views, parts), writing outputs
(pixel type, compression), sizes and number arguments."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field

DATA_FORMATS = ("half", "float", "uint8", "uint16")


def parse_size(text: str) -> tuple[int, int]:
    """'512x256' -> (width, height); '512' -> (512, 512)."""
    try:
        if "x" in text.lower():
            w, h = text.lower().split("x")
            size = int(w), int(h)
        else:
            size = int(text), int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 512x512, not {text!r}") from None
    if min(size) <= 0 or max(size) > 65536:
        raise argparse.ArgumentTypeError(f"size {text!r} out of range 1..65536")
    return size


def parse_number(text: str, conv, what: str):
    """``conv(text)``, or an argparse error saying the text is not ``what``."""
    try:
        return conv(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None


def finite_float(text: str) -> float:
    """An argparse type: a finite number (no nan, inf)."""
    v = parse_number(text, float, "a number")
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be greater than 0")
    return v


def nonnegative_int(text: str) -> int:
    """An argparse type: an integer from 0 to 2^31 - 1 (what a kernel argument holds)."""
    v = parse_number(text, int, "a whole number")
    if not 0 <= v < 2**31:
        raise argparse.ArgumentTypeError(f"{text!r} is out of range 0..2147483647")
    return v


def add_output(p: argparse.ArgumentParser, required: bool = True,
               help: str = "output file; the extension picks the format (.png, .jpg, .tif, .exr)") -> None:
    """``-o OUT`` plus oiiotool's ``-d TYPE`` and ``--compression NAME``."""
    p.add_argument("-o", "--output", required=required, metavar="OUT", help=help)
    add_write_options(p, "the output file")


def add_write_options(p: argparse.ArgumentParser, what: str) -> None:
    """oiiotool's ``-d TYPE`` and ``--compression NAME`` for ``what`` (dest ``data_format``,
    ``compression``; see :func:`write_kwargs`)."""
    p.add_argument("-d", "--data-format", dest="data_format", choices=DATA_FORMATS, default=None,
                   metavar="TYPE", help=f"pixel type of {what}, as oiiotool -d: half, float, "
                   "uint8, uint16 (default: the source's; half stays half)")
    p.add_argument("--compression", metavar="NAME", default=None,
                   help=f"compression of {what}, as oiiotool: EXR none, rle, zips, zip, piz, pxr24, "
                   "b44, b44a, dwaa, dwab (zip:4 sets a level); default: the source's")


def write_kwargs(args: argparse.Namespace) -> dict:
    """``dtype`` and ``compression`` for write_image/write_parts from ``add_output``'s options."""
    return {"dtype": getattr(args, "data_format", None), "compression": getattr(args, "compression", None)}


def write_output(args: argparse.Namespace, img) -> None:
    """Write ``img`` to ``args.output`` with the -d/--compression choices."""
    from gpgpu_fx.io import write_image

    write_image(args.output, img, **write_kwargs(args))


def add_view_args(p: argparse.ArgumentParser) -> None:
    """``--part`` and ``--view`` for commands that read one image of a multi-part file."""
    p.add_argument("--part", metavar="NAME|N", default=None,
                   help="part (subimage) to read, by name or index (default: the colour part of "
                   "every view)")
    p.add_argument("--view", metavar="NAME", default=None,
                   help="stereo view to read (left, right); default: every view of a multi-view "
                   "file, each written back as its own part or layer")


@dataclass
class ViewInput:
    """One view's image of an input file, and how to find its other channels."""

    path: str
    image: object  # gpgpu_fx.io.Image
    view: str | None = None
    prefix: str = ""  # a single-part multi-view file's layer prefix for this view ("left.")
    parts: list = field(default_factory=list)  # PartInfo of the file

    def channel(self, name: str):
        """Channel (or layer) ``name`` of the same view: the part of this view that has it,
        or ``prefix + name`` in a single-part multi-view file."""
        from gpgpu_fx.io import read_image

        if self.prefix:
            return read_image(self.path, self.prefix + name)
        if self.view is not None:
            for p in self.parts:
                if p.view == self.view and (name in p.channels or any(c.startswith(name + ".") for c in p.channels)):
                    return read_image(self.path, name, part=p.index)
        return read_image(self.path, name)


def _views(info) -> tuple[list[str], bool]:
    """The file's views and whether they live in separate parts."""
    part_views = [p.view for p in info.parts if p.view]
    if part_views:
        return list(dict.fromkeys(part_views)), True
    return list(_multiview(info.path)), False


def _multiview(path: str) -> tuple[str, ...]:
    """A single-part multi-view file's views (its ``multiView`` attribute), default first."""
    from gpgpu_fx.io import header_attributes

    v = header_attributes(path, 0).get("multiView")
    return tuple(v[1]) if v and isinstance(v[1], (list, tuple)) else ()


def read_views(path: str, channels: str | None, command: str, part=None, view: str | None = None,
               min_channels: int = 1) -> list[ViewInput]:
    """The colour image(s) a command processes: one per view of a multi-view file (a
    stereo pair gives two), one otherwise. ``part`` or ``view`` picks one."""
    from gpgpu_fx.errors import UsageError
    from gpgpu_fx.io import image_info

    info = image_info(path)
    views, by_part = _views(info)
    if view is not None and view not in views:
        raise UsageError(f"{path} has no view {view!r}; "
                         + (f"views: {', '.join(views)}" if views else "it is not a multi-view file"))
    if part is not None or not views or (channels is not None and view is None):
        img = read_color(path, channels, command, min_channels, part=part)
        return [ViewInput(path, img, img.meta.view, parts=info.parts)]
    chosen = [view] if view is not None else views
    out = []
    for v in chosen:
        if by_part:
            cands = [p for p in info.parts if p.view == v]
            pick = next((p for p in cands if {"R", "G", "B"} <= set(p.channels)), None)
            if pick is None and channels is None:
                pick = next((p for p in cands if len(p.channels) <= 4), None)
            if pick is None:
                raise UsageError(f"{path}: view {v!r} has no part with R, G, B; pick one with --part")
            img = read_color(path, channels, command, min_channels, part=pick.index)
            out.append(ViewInput(path, img, v, parts=info.parts))
        else:
            prefix = "" if v == views[0] else f"{v}."
            chans = channels or ",".join(prefix + c for c in ("R", "G", "B", "A")
                                         if prefix + c in info.parts[0].channels)
            img = read_color(path, chans or None, command, min_channels)
            out.append(ViewInput(path, img, v, prefix, info.parts))
    return out


def write_views(args: argparse.Namespace, views: list[ViewInput], results: list) -> None:
    """Write one result per view: a multi-part EXR with each view's part (name, view,
    windows kept) for a multi-part source, one part holding every view's layer for a
    single-part multi-view source, else the one image."""
    import numpy as np

    from gpgpu_fx.errors import UsageError
    from gpgpu_fx.io import Image, write_image, write_parts

    if len(views) == 1:
        write_output(args, results[0])
        return
    if not args.output.lower().endswith(".exr"):
        raise UsageError(f"{views[0].path} holds views {', '.join(v.view for v in views)}; write "
                         "them to an .exr, or pick one with --view")
    if views[0].prefix == "" and views[1].prefix == "":  # one part per view
        write_parts(args.output, results, **write_kwargs(args))
        return
    arrays, names = [], []
    for v, r in zip(views, results):
        a = np.asarray(r)
        a = a[..., None] if a.ndim == 2 else a
        arrays.append(a)
        own = list(r.meta.channels) if getattr(r, "meta", None) else []
        if len(own) != a.shape[2]:
            own = ["Y"] if a.shape[2] == 1 else ["R", "G", "B", "A"][: a.shape[2]]
        names += [n if n.startswith(v.prefix) else v.prefix + n for n in own]
    meta = results[0].meta.with_channels(names) if getattr(results[0], "meta", None) else None
    write_image(args.output, Image(np.concatenate(arrays, axis=2), meta) if meta else np.concatenate(arrays, axis=2),
                channels=names, **write_kwargs(args))


def read_color(path: str, channels: str | None, command: str, min_channels: int = 1, part=None):
    """Read the colour channels of ``path`` for an image effect.

    With ``channels`` given, exactly those. Otherwise R, G, B (and A) when the file has
    them beside other channels (a G-buffer, a multi-layer file), else every channel.
    More than four channels, or fewer than ``min_channels``, is a usage error that names
    what the file has.
    """
    from gpgpu_fx.errors import UsageError
    from gpgpu_fx.io import read_image

    img = read_image(path, channels, part=part)
    names = img.meta.channels
    rgba = [c for c in ("R", "G", "B", "A") if c in names]
    if channels is None and len(rgba) >= 3 and len(rgba) < len(names):
        img = read_image(path, rgba, part=img.meta.part_index)  # read again: only the channels used
    n = 1 if img.ndim == 2 else img.shape[2]
    if not min_channels <= n <= 4:
        raise UsageError(f"{path}: {command} takes {min_channels} to 4 channels, got {n} "
                         f"({', '.join(img.meta.channels)}); choose them with --channels")
    return img


def command_parser(sub: argparse._SubParsersAction, name: str, help: str, description: str,
                   epilog: str = "") -> argparse.ArgumentParser:
    """A subcommand's parser; the epilog's examples keep their line breaks."""
    return sub.add_parser(name, help=help, description=description, epilog=epilog,
                          formatter_class=argparse.RawDescriptionHelpFormatter)


def texture_parser(sub: argparse._SubParsersAction, name: str, help: str, description: str,
                   epilog: str) -> argparse.ArgumentParser:
    """A parser for a command that generates an image: ``-o OUT`` and ``--size WxH``."""
    p = command_parser(sub, name, help, description, epilog)
    add_output(p)
    p.add_argument("--size", type=parse_size, default=(512, 512), metavar="WxH",
                   help="image size in pixels (default 512x512)")
    return p


FLOAT_FILES = ("exr", "tif", "tiff", "hdr", "pfm")


def require_float_file(args: argparse.Namespace, what: str) -> None:
    """UsageError when ``--raw`` asks for values an 8-bit output file cannot hold."""
    from gpgpu_fx.errors import UsageError

    if args.raw and args.output.lower().rsplit(".", 1)[-1] not in FLOAT_FILES:
        raise UsageError(f"--raw {what}, which only float files hold (.exr, .tif)")
