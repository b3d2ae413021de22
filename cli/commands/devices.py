"""`gpgpu-fx devices`: list OpenCL platforms and devices, default marked."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("devices", help="list OpenCL platforms and devices (default marked *)",
                       description="List every OpenCL device; the one used by default is marked *. "
                       "Select another with --device INDEX|NAME or GPGPU_FX_DEVICE.")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from gpgpu_fx.errors import NoDeviceError
    from gpgpu_fx.runtime import NO_DEVICE_HINT, default_index, list_devices

    devs = list_devices()
    if not devs:
        raise NoDeviceError(NO_DEVICE_HINT)
    default = default_index()  # main() put --device into GPGPU_FX_DEVICE
    console = Console()
    if not console.is_terminal:  # piped: whole lines, nothing cut to fit 80 columns
        for d in devs:
            print(f"{'*' if d.index == default else ' '} {d.index}: {d.label} ({d.type}, "
                  f"{d.compute_units} units, {d.global_mem / 2**30:.1f} GiB, "
                  f"fp64 {'yes' if d.fp64 else 'no'})")
        return 0
    t = Table(title="OpenCL devices")
    for col in ("", "index", "platform", "device", "type", "units", "memory", "fp64"):
        t.add_column(col)
    for d in devs:
        t.add_row("*" if d.index == default else "", str(d.index), d.platform, d.name, d.type,
                  str(d.compute_units), f"{d.global_mem / 2**30:.1f} GiB", "yes" if d.fp64 else "no")
    console.print(t)
    return 0
