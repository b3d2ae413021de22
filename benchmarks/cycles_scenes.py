"""Render Cycles G-buffers with an AO pass: SSAO validation scenes beside ../shared/data/blender.

Needs Blender as a Python module (the ``bpy`` package on PyPI, about 1 GB installed; its
wheels are built for one Python minor version: bpy 5.0.1 for CPython 3.11)::

    python3.11 -m venv /work/venv-bpy && . /work/venv-bpy/bin/activate
    pip install -e ".[cycles]"          # gpgpu-fx plus bpy
    python benchmarks/cycles_scenes.py                  # every scene and AO distance
    python benchmarks/cycles_scenes.py --scenes rings --noise   # one scene, with its noise
    python benchmarks/cycles_scenes.py --list

Output (``--out``, default :func:`gpgpu_fx.scenes.cycles.cache_dir`: ``$GPGPU_FX_CYCLES_DIR``
or ``~/.cache/gpgpu_fx/cycles``) is the layout of ``../shared/data/blender``: per scene
and AO distance one multi-part OpenEXR ``<scene>_ao<distance>.exr`` (Blender's multilayer
EXR, parts ``ViewLayer.Combined`` RGBA, ``ViewLayer.Depth`` Z, ``ViewLayer.Position`` XYZ,
``ViewLayer.Normal`` XYZ, ``ViewLayer.Ambient Occlusion`` RGB; world space, Blender's
z-up axes, planar depth, AO 1 = open) and ``<scene>_ao<distance>.json`` (the camera's world
matrix, lens, sensor width, resolution, ``ao_distance``, samples, seed, render seconds,
Blender version). Files are half float unless ``--float``. A render that exists is kept
unless ``--force``.

Scenes (none of them one of the four shared ones):

``floaters``   exterior ground: a Suzanne, a torus, an icosphere and a tipped cube hovering at
               gaps from 0.1 to 0.6, a cone resting beside them;
``scaffold``   thin structures before a wall: a climbing frame of thin bars, a ladder
               leaning on the wall, a shelf on thin brackets, a pole;
``rings``      tori: rings stacked on a post, a torus leaning on a block, concentric tori lying
               flat, a chain of three linked tori;
``attic``      an interior under a sloped roof: a partition wall with a doorway, a bed, a
               bookcase of shelves, a lamp hanging on a thin cord;
``plaza``      an exterior at a larger scale: houses with pitched roofs, an arcade of
               pillars, a tree, benches; sky at the top of the frame;
``workshop``   an interior under a flat ceiling: a workbench on thin legs, a wall rack of
               thin shelves, a stool, a stack of crates, a pipe under the ceiling, an alcove;
``gallery``    an interior with free-standing thin boards: display panels at angles, an open
               shelf unit standing in the room, a bench, a plinth with a sphere;
``cellar``     an interior under a low flat ceiling: a row of square pillars under a beam,
               barrels lying and standing, a folding screen of thin panels, a low table on
               slab legs, a ball in a corner.

``--noise`` renders each chosen file a second time with another seed and prints the AO
pass's noise: the RMS difference of the two over foreground pixels divided by sqrt(2)
(the noise of one render). Renders run on the CPU with every Blender thread unless
``--threads``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

# scene -> AO distances rendered (gallery at 3 and cellar at 2.5 were rendered and dropped:
# rays that long reach the room's off-screen walls and ceiling from every pixel, and even the
# screen-space march correlates 0.003 and 0.32 with Cycles there)
AO_DISTANCES = {
    "floaters": (0.5, 1.5, 3.0),
    "scaffold": (0.25, 1.0),
    "rings": (0.5, 1.5),
    "attic": (0.75, 2.5),
    "plaza": (1.0, 4.0),
    "workshop": (1.0, 3.0),
    "gallery": (1.0, 2.0),
    "cellar": (1.0, 1.75),
}


# -- scene building (bpy) -------------------------------------------------------------------
def _bpy():
    try:
        import bpy
    except ImportError:
        sys.exit("cycles_scenes: needs the bpy package (Blender as a Python module): "
                 "pip install 'gpgpu-fx[cycles]' in a Python 3.11 venv (see this script's docstring)")
    return bpy


def _smooth(bpy, obj, smooth: bool = True) -> None:
    for p in obj.data.polygons:
        p.use_smooth = smooth


def _add(bpy, kind: str, loc=(0, 0, 0), rot=(0, 0, 0), scale=(1, 1, 1), smooth=False, **kw):
    """Add a mesh primitive (``kind``: bpy.ops.mesh.primitive_<kind>_add) and return it."""
    getattr(bpy.ops.mesh, f"primitive_{kind}_add")(location=loc, rotation=rot, **kw)
    obj = bpy.context.active_object
    obj.scale = scale
    if smooth:
        _smooth(bpy, obj)
    return obj


def _box(bpy, lo, hi, rot_z: float = 0.0):
    """An axis-aligned box from corner ``lo`` to ``hi`` (then turned about z)."""
    c = [(a + b) / 2 for a, b in zip(lo, hi)]
    s = [(b - a) / 2 for a, b in zip(lo, hi)]
    return _add(bpy, "cube", c, (0, 0, rot_z), s, size=2.0)


def _bar(bpy, p0, p1, r: float, vertices: int = 16):
    """A cylinder of radius ``r`` from point ``p0`` to ``p1``."""
    d = [b - a for a, b in zip(p0, p1)]
    length = math.sqrt(sum(x * x for x in d))
    c = [(a + b) / 2 for a, b in zip(p0, p1)]
    pitch = math.acos(max(-1.0, min(1.0, d[2] / length)))
    yaw = math.atan2(d[1], d[0])
    return _add(bpy, "cylinder", c, (0, pitch, yaw), smooth=True, radius=r, depth=length,
                vertices=vertices)


def _ground(bpy, size: float = 60.0):
    return _add(bpy, "plane", (0, 0, 0), size=size)


def _floaters(bpy):
    _ground(bpy)
    m = _add(bpy, "monkey", (-1.2, 0.2, 0.0), (math.radians(-20), 0, math.radians(25)), smooth=True)
    m.modifiers.new("sub", "SUBSURF").levels = 2
    bpy.context.view_layer.update()
    m.location.z += 0.35 - min((m.matrix_world @ v.co).z for v in m.data.vertices)  # gap 0.35
    _add(bpy, "torus", (0.4, -0.6, 0.25 + 0.1), (math.radians(8), 0, 0), smooth=True,
         major_radius=0.7, minor_radius=0.25, major_segments=64, minor_segments=24)  # gap 0.1
    _add(bpy, "ico_sphere", (1.5, 1.1, 0.6 + 0.6), smooth=True, radius=0.6, subdivisions=5)  # gap 0.6
    c = _add(bpy, "cube", (0.0, 1.6, 0.0), (math.radians(35), math.radians(30), 0), size=0.8)
    bpy.context.view_layer.update()
    c.location.z += 0.15 - min((c.matrix_world @ v.co).z for v in c.data.vertices)  # gap 0.15
    _add(bpy, "cone", (2.2, -0.9, 0.5), smooth=False, radius1=0.45, depth=1.0, vertices=48)
    return (8.6, -7.4, 4.4), (0.3, 0.3, 0.4), 40.0


def _scaffold(bpy):
    _ground(bpy)
    _box(bpy, (-8, 2.0, 0), (8, 2.3, 6))  # the wall, its face at y = 2
    r = 0.03
    xs, ys, zs = (-2.0, -1.2, -0.4, 0.4), (0.4, 1.2), (0.02, 0.8, 1.6)
    for x in xs:
        for y in ys:
            _bar(bpy, (x, y, 0), (x, y, 1.6 + r), r)
    for z in zs[1:]:
        for y in ys:
            _bar(bpy, (xs[0], y, z), (xs[-1], y, z), r)
        for x in xs:
            _bar(bpy, (x, ys[0], z), (x, ys[1], z), r)
    # a ladder leaning on the wall: rails from the floor to the wall at height 2.4
    foot, top = (1.2, 1.0, 0.0), (1.2, 2.0 - 0.03, 2.4)
    for dx in (-0.25, 0.25):
        _bar(bpy, (foot[0] + dx, foot[1], foot[2]), (top[0] + dx, top[1], top[2]), 0.03)
    for k in range(1, 8):
        t = k / 8
        p = [a + t * (b - a) for a, b in zip(foot, top)]
        _bar(bpy, (p[0] - 0.25, p[1], p[2]), (p[0] + 0.25, p[1], p[2]), 0.02)
    # a shelf on two thin brackets, 1.3 up the wall
    _box(bpy, (2.1, 1.55, 1.3), (3.3, 2.0, 1.34))
    for x in (2.3, 3.1):
        _bar(bpy, (x, 1.62, 1.3), (x, 2.0, 1.0), 0.015)
    _bar(bpy, (2.6, 0.3, 0.0), (2.6, 0.3, 2.2), 0.04)  # a pole
    _add(bpy, "uv_sphere", (2.6, 0.3, 2.26), smooth=True, radius=0.08)
    return (1.0, -5.0, 2.4), (0.6, 1.0, 0.9), 45.0


def _rings(bpy):
    _ground(bpy)
    # rings stacked on a post
    _bar(bpy, (-1.6, 0.8, 0.0), (-1.6, 0.8, 1.4), 0.05)
    for k, (R, rr) in enumerate(((0.45, 0.12), (0.36, 0.1), (0.28, 0.09))):
        z = 0.12 + sum((0.24, 0.2, 0.18)[:k]) + [0, 0.0, 0.0][k]
        _add(bpy, "torus", (-1.6, 0.8, z), smooth=True, major_radius=R, minor_radius=rr,
             major_segments=64, minor_segments=24)
    # a torus standing, leaning on a block
    _box(bpy, (0.2, 0.9, 0.0), (1.0, 1.5, 0.7))
    _add(bpy, "torus", (0.6, 0.62, 0.52), (math.radians(78), 0, 0), smooth=True,
         major_radius=0.45, minor_radius=0.1, major_segments=64, minor_segments=24)
    # concentric tori lying flat
    for R, rr in ((0.9, 0.12), (0.55, 0.1), (0.25, 0.08)):
        _add(bpy, "torus", (1.9, -0.6, rr), smooth=True, major_radius=R, minor_radius=rr,
             major_segments=64, minor_segments=24)
    # a chain of three linked tori lying on the ground
    for k in range(3):
        x = -1.4 + 0.75 * k
        stand = k % 2 == 1
        _add(bpy, "torus", (x, -1.2, 0.4 if stand else 0.09),
             (math.radians(90) if stand else 0.0, 0, 0), smooth=True,
             major_radius=0.4, minor_radius=0.09, major_segments=64, minor_segments=24)
    return (4.2, -5.0, 3.3), (0.1, -0.1, 0.35), 42.0


def _attic(bpy):
    # floor 8 x 6, walls to 1.2, a pitched roof meeting at 3.2 along x
    _box(bpy, (-4.3, -3.3, -0.3), (4.3, 3.3, 0.0))
    _box(bpy, (-4.3, -3.3, 0.0), (-4.0, 3.3, 3.4))       # gable walls
    _box(bpy, (4.0, -3.3, 0.0), (4.3, 3.3, 3.4))
    _box(bpy, (-4.0, -3.3, 0.0), (4.0, -3.0, 1.2))       # knee walls
    _box(bpy, (-4.0, 3.0, 0.0), (4.0, 3.3, 1.2))
    pitch = math.atan2(3.2 - 1.2, 3.0)
    half = math.hypot(3.0, 2.0) / 2
    for s in (-1, 1):
        roof = _box(bpy, (-4.0, -half - 0.1, -0.12), (4.0, half + 0.1, 0.12))
        roof.location = (0.0, s * 1.5, 2.2)
        roof.rotation_euler = (-s * pitch, 0, 0)
    # a partition with a doorway at x = -1
    _box(bpy, (-1.1, -3.0, 0.0), (-0.95, -0.3, 3.2))
    _box(bpy, (-1.1, 0.6, 0.0), (-0.95, 3.0, 3.2))
    _box(bpy, (-1.1, -0.3, 2.0), (-0.95, 0.6, 3.2))
    # a bed against the knee wall
    _box(bpy, (0.4, 1.0, 0.0), (2.4, 3.0, 0.45))
    _box(bpy, (0.4, 1.0, 0.45), (0.7, 3.0, 0.9))
    # a bookcase: a frame with four shelves, open at the front
    x0, x1, y0, y1 = 0.3, 1.45, -2.95, -2.6
    _box(bpy, (x0, y0, 0.0), (x0 + 0.04, y1, 1.15))
    _box(bpy, (x1 - 0.04, y0, 0.0), (x1, y1, 1.15))
    _box(bpy, (x0, y0, 0.0), (x1, y0 + 0.02, 1.15))
    for z in (0.0, 0.28, 0.56, 0.84, 1.12):
        _box(bpy, (x0, y0, z), (x1, y1, z + 0.03))
    # a lamp on a thin cord from the ridge
    _bar(bpy, (1.5, -0.5, 3.2), (1.5, -0.5, 2.1), 0.008, vertices=8)
    _add(bpy, "uv_sphere", (1.5, -0.5, 1.95), smooth=True, radius=0.15)
    bpy.ops.object.light_add(type="POINT", location=(0.5, -0.3, 2.2))
    bpy.context.active_object.data.energy = 120
    return (3.7, 0.6, 1.8), (-1.0, -1.0, 0.8), 60.0


def _mesh(bpy, name: str, verts, faces):
    """A mesh object from vertices and faces (each face a tuple of vertex indices)."""
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(map(float, v)) for v in verts], [], [tuple(f) for f in faces])
    me.update()
    obj = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def _plaza(bpy):
    _ground(bpy, 200.0)

    def house(x, y, w, d, h, rot):
        """A block of w x d x h with a pitched roof (ridge along its width, eaves 0.3 out)."""
        b = _box(bpy, (-w / 2, -d / 2, 0), (w / 2, d / 2, h))
        e, rh = d / 2 + 0.3, 0.35 * d
        roof = _mesh(bpy, "roof", [(-w / 2 - 0.2, -e, h), (w / 2 + 0.2, -e, h), (w / 2 + 0.2, e, h),
                                   (-w / 2 - 0.2, e, h), (-w / 2 - 0.2, 0, h + rh), (w / 2 + 0.2, 0, h + rh)],
                     [(0, 1, 5, 4), (2, 3, 4, 5), (0, 4, 3), (1, 2, 5), (0, 3, 2, 1)])
        for o in (b, roof):
            o.rotation_euler = (0, 0, rot)
            o.location = (x, y, o.location[2] if o is b else 0.0)
        return b

    house(-6.0, 6.0, 5.0, 4.0, 3.5, 0.1)
    house(1.0, 9.0, 6.0, 4.5, 5.0, -0.05)
    house(8.0, 4.0, 4.0, 4.0, 3.0, 0.6)
    # an arcade: a slab roof on a row of pillars
    for k in range(7):
        _bar(bpy, (-5.0 + 1.4 * k, 1.0, 0.0), (-5.0 + 1.4 * k, 1.0, 3.0), 0.18)
    _box(bpy, (-5.4, 0.6, 3.0), (3.8, 3.2, 3.4))
    _box(bpy, (-5.4, 2.8, 0.0), (3.8, 3.2, 3.0))
    # a tree
    _bar(bpy, (4.0, -2.0, 0.0), (4.0, -2.0, 2.4), 0.2)
    _add(bpy, "ico_sphere", (4.0, -2.0, 3.4), smooth=True, radius=1.4, subdivisions=4)
    # benches: a plank on two blocks
    for x, y in ((-2.0, -2.0), (0.8, -3.2)):
        _box(bpy, (x - 0.9, y - 0.25, 0.42), (x + 0.9, y + 0.25, 0.5))
        for dx in (-0.7, 0.7):
            _box(bpy, (x + dx - 0.08, y - 0.2, 0.0), (x + dx + 0.08, y + 0.2, 0.42))
    return (4.5, -17.5, 5.0), (0.5, 2.0, 2.3), 40.0


def _room(bpy, hx: float, hy: float, h: float, t: float = 0.2) -> None:
    """A closed room over [-hx, hx] x [-hy, hy] x [0, h]: floor, flat ceiling and four walls,
    each t thick."""
    _box(bpy, (-hx - t, -hy - t, -t), (hx + t, hy + t, 0.0))
    _box(bpy, (-hx - t, -hy - t, h), (hx + t, hy + t, h + t))
    _box(bpy, (-hx - t, -hy - t, 0.0), (-hx, hy + t, h))
    _box(bpy, (hx, -hy - t, 0.0), (hx + t, hy + t, h))
    _box(bpy, (-hx, hy, 0.0), (hx, hy + t, h))
    _box(bpy, (-hx, -hy - t, 0.0), (hx, -hy, h))


def _workshop(bpy):
    _room(bpy, 3.5, 2.5, 2.8)  # 7 x 5 x 2.8
    # an alcove: two wall stubs and a lintel in front of the back wall
    _box(bpy, (0.9, 1.7, 0.0), (1.05, 2.5, 2.8))
    _box(bpy, (2.45, 1.7, 0.0), (2.6, 2.5, 2.8))
    _box(bpy, (1.05, 1.7, 2.2), (2.45, 2.5, 2.8))
    # a workbench along the left wall: a top 0.05 thick on four legs 0.06 square, a low shelf
    _box(bpy, (-3.45, -1.2, 0.85), (-2.65, 1.2, 0.9))
    for x in (-3.4, -2.76):
        for y in (-1.15, 1.09):
            _box(bpy, (x, y, 0.0), (x + 0.06, y + 0.06, 0.85))
    _box(bpy, (-3.4, -1.15, 0.2), (-2.7, 1.15, 0.23))
    # a wall rack on the back wall: two uprights and five thin shelves
    for x in (-1.9, -0.1):
        _box(bpy, (x, 2.15, 0.0), (x + 0.04, 2.5, 2.0))
    for z in (0.1, 0.5, 0.9, 1.3, 1.7):
        _box(bpy, (-1.9, 2.15, z), (-0.06, 2.5, z + 0.025))
    # a stool: a round seat on three thin legs
    _add(bpy, "cylinder", (0.2, 0.0, 0.62), smooth=True, radius=0.22, depth=0.04, vertices=32)
    for k in range(3):
        a = 2 * math.pi * k / 3
        _bar(bpy, (0.2 + 0.28 * math.cos(a), 0.28 * math.sin(a), 0.0),
             (0.2 + 0.15 * math.cos(a), 0.15 * math.sin(a), 0.6), 0.018, vertices=12)
    # a stack of crates, the top one turned
    _box(bpy, (1.4, 0.3, 0.0), (2.25, 1.15, 0.6))
    _box(bpy, (2.3, 0.4, 0.0), (2.95, 1.05, 0.5))
    _box(bpy, (-0.3, -0.3, 0.6), (0.3, 0.3, 1.0), rot_z=0.5).location = (1.8, 0.7, 0.8)
    # a pipe under the ceiling along the right wall, on two hangers
    _bar(bpy, (3.2, -2.5, 2.55), (3.2, 2.5, 2.55), 0.06)
    for y in (-1.0, 1.2):
        _bar(bpy, (3.2, y, 2.61), (3.2, y, 2.8), 0.01, vertices=8)
    bpy.ops.object.light_add(type="POINT", location=(0.0, 0.0, 2.5))
    bpy.context.active_object.data.energy = 150
    return (3.2, -2.3, 1.7), (-0.6, 1.4, 0.9), 75.0


def _gallery(bpy):
    _room(bpy, 4.5, 3.5, 3.2)  # 9 x 7 x 3.2
    # display panels 0.05 thick standing free on the floor, each turned about z
    for x, y, w, h, rot in ((-2.6, 1.2, 1.6, 2.0, 0.3), (0.2, 2.2, 2.0, 2.2, -0.15),
                            (2.4, 0.6, 1.4, 1.8, 1.2), (-1.0, -0.8, 1.2, 1.6, -0.9)):
        _box(bpy, (-w / 2, -0.025, 0.0), (w / 2, 0.025, h), rot_z=rot).location = (x, y, h / 2)
    # an open shelf unit standing in the room: two end boards and four shelves 0.03 thick
    for x in (-0.4, 0.96):
        _box(bpy, (x, -2.3, 0.0), (x + 0.04, -1.9, 1.6))
    for z in (0.15, 0.55, 0.95, 1.35):
        _box(bpy, (-0.36, -2.3, z), (0.96, -1.9, z + 0.03))
    # a bench: a plank on two thin slab legs
    _box(bpy, (1.6, -1.6, 0.42), (3.2, -1.2, 0.47))
    for x in (1.75, 3.0):
        _box(bpy, (x, -1.55, 0.0), (x + 0.04, -1.25, 0.42))
    # a plinth with a sphere on it
    _box(bpy, (-3.6, -2.6, 0.0), (-3.0, -2.0, 0.9))
    _add(bpy, "uv_sphere", (-3.3, -2.3, 1.15), smooth=True, radius=0.25, segments=48, ring_count=24)
    bpy.ops.object.light_add(type="POINT", location=(0.0, 0.0, 2.9))
    bpy.context.active_object.data.energy = 200
    return (3.9, -3.1, 1.9), (-1.0, 0.9, 0.9), 70.0


def _cellar(bpy):
    _room(bpy, 4.0, 3.0, 2.4)  # 8 x 6 x 2.4, a low ceiling
    # a row of square pillars 0.3 wide, and a beam over them under the ceiling
    for x in (-2.0, 0.0, 2.0):
        _box(bpy, (x - 0.15, 0.35, 0.0), (x + 0.15, 0.65, 2.4))
    _box(bpy, (-4.0, 0.4, 2.15), (4.0, 0.6, 2.4))
    # barrels lying on their side along the back wall, one standing on its end
    for x in (-3.2, -2.45):
        _add(bpy, "cylinder", (x, 2.4, 0.34), (math.pi / 2, 0.0, 0.0), smooth=True, radius=0.34,
             depth=0.9, vertices=40)
    _add(bpy, "cylinder", (-1.4, 2.5, 0.45), smooth=True, radius=0.3, depth=0.9, vertices=40)
    # a folding screen: three panels 0.03 thick standing at angles to each other
    for x, y, rot in ((1.2, -1.2, 0.6), (1.9, -1.55, -0.2), (2.65, -1.35, 0.7)):
        _box(bpy, (-0.38, -0.015, 0.0), (0.38, 0.015, 1.7), rot_z=rot).location = (x, y, 0.85)
    # a low table: a slab top 0.04 thick on two slab legs, a box under it
    _box(bpy, (-2.2, -1.9, 0.5), (-0.8, -1.1, 0.54))
    for x in (-2.15, -0.89):
        _box(bpy, (x, -1.85, 0.0), (x + 0.04, -1.15, 0.5))
    _box(bpy, (-1.8, -1.7, 0.0), (-1.3, -1.3, 0.3))
    # a ball in the corner of the floor and the right wall
    _add(bpy, "uv_sphere", (3.6, -2.6, 0.4), smooth=True, radius=0.4, segments=48, ring_count=24)
    bpy.ops.object.light_add(type="POINT", location=(0.0, -1.0, 2.1))
    bpy.context.active_object.data.energy = 150
    return (-3.5, -2.6, 1.6), (1.2, 1.4, 0.7), 78.0


SCENES = dict(floaters=_floaters, scaffold=_scaffold, rings=_rings, attic=_attic, plaza=_plaza,
              workshop=_workshop, gallery=_gallery, cellar=_cellar)


def _look_at(bpy, cam, eye, target) -> None:
    from mathutils import Vector

    cam.location = eye
    cam.rotation_euler = (Vector(target) - Vector(eye)).to_track_quat("-Z", "Y").to_euler()


def build(name: str, width: int, height: int):
    """A fresh Blender scene ``name`` with camera, sky, sun, the G-buffer and AO passes."""
    bpy = _bpy()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    eye, target, fov_x = SCENES[name](bpy)
    cam_data = bpy.data.cameras.new("cam")
    cam_data.sensor_fit = "HORIZONTAL"
    cam_data.sensor_width = 36.0
    cam_data.lens = 18.0 / math.tan(math.radians(fov_x) / 2)
    cam_data.clip_end = 1000.0
    cam = bpy.data.objects.new("cam", cam_data)
    sc.collection.objects.link(cam)
    sc.camera = cam
    _look_at(bpy, cam, eye, target)
    bpy.ops.object.light_add(type="SUN", rotation=(math.radians(40), math.radians(20), math.radians(30)))
    bpy.context.active_object.data.energy = 2.0
    world = bpy.data.worlds.new("sky")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs[0].default_value = (0.3, 0.4, 0.6, 1.0)
    sc.world = world
    r = sc.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, 100
    sc.cycles.device = "CPU"
    sc.cycles.use_adaptive_sampling = False  # adaptive sampling would stop on the beauty's noise
    sc.cycles.use_denoising = False
    sc.cycles.max_bounces = 2
    vl = sc.view_layers[0]
    vl.name = "ViewLayer"
    for p in ("combined", "z", "position", "normal", "ambient_occlusion"):
        setattr(vl, f"use_pass_{p}", True)
    return bpy, sc, cam


def render(name: str, ao_distance: float, out: Path, *, width: int, height: int, samples: int,
           seed: int, half: bool, threads: int) -> dict:
    """Render scene ``name`` with AO rays capped at ``ao_distance`` to ``out`` (.exr) and its
    camera JSON beside it; returns the JSON's content."""
    bpy, sc, cam = build(name, width, height)
    sc.world.light_settings.distance = ao_distance
    sc.cycles.samples = samples
    sc.cycles.seed = seed
    if threads:
        sc.render.threads_mode = "FIXED"
        sc.render.threads = threads
    im = sc.render.image_settings
    im.media_type = "MULTI_LAYER_IMAGE"
    im.file_format = "OPEN_EXR_MULTILAYER"
    im.color_depth = "16" if half else "32"
    im.exr_codec = "ZIP"
    tmp = out.with_name(out.stem + ".partial.exr")
    sc.render.filepath = str(tmp)
    t = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    seconds = time.perf_counter() - t
    if half:
        _to_half(tmp)
    tmp.replace(out)
    meta = dict(camera_matrix_world=[list(row) for row in cam.matrix_world],
                lens_mm=cam.data.lens, sensor_width_mm=cam.data.sensor_width,
                resolution=[width, height], ao_distance=ao_distance,
                render_seconds=round(seconds, 1), blender=bpy.app.version_string,
                spp=samples, seed=seed, half=half, scene=name)
    out.with_suffix(".json").write_text(json.dumps(meta, indent=1))
    return meta


def _to_half(path: Path) -> None:
    """Rewrite every part of ``path`` as half float (Blender keeps its data passes, depth,
    position and normal, at 32 bits whatever the colour depth), ZIP-compressed, through a
    temporary name."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    parts = []
    while inp.seek_subimage(len(parts), 0):
        spec = oiio.ImageSpec(inp.spec())
        pixels = inp.read_image(len(parts), 0, 0, spec.nchannels, oiio.FLOAT)
        spec.set_format(oiio.HALF)
        spec.attribute("compression", "zip")
        parts.append((spec, pixels))
    inp.close()
    tmp = path.with_name(path.stem + ".half.exr")
    out = oiio.ImageOutput.create(str(tmp))
    out.open(str(tmp), [s for s, _ in parts])
    for k, (spec, pixels) in enumerate(parts):
        if k:
            out.open(str(tmp), spec, "AppendSubimage")
        out.write_image(pixels)
    out.close()
    tmp.replace(path)


def _noise(a: Path, b: Path) -> tuple[float, float]:
    """The AO pass's noise of one render: the RMS difference of two seeds / sqrt(2), over
    the foreground and over the occluded part of it (AO < 0.95 in either)."""
    import numpy as np

    from gpgpu_fx.scenes.cycles import load

    ga, gb = load(a), load(b)
    m = ga.mask & gb.mask
    d = ga.ao.astype(np.float64) - gb.ao
    occ = m & ((ga.ao < 0.95) | (gb.ao < 0.95))
    return float(np.sqrt(np.mean(d[m] ** 2) / 2)), float(np.sqrt(np.mean(d[occ] ** 2) / 2))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="*", default=list(SCENES), choices=list(SCENES))
    ap.add_argument("--distances", type=float, nargs="*", default=None,
                    help="AO distances (default: each scene's own, see AO_DISTANCES)")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default $GPGPU_FX_CYCLES_DIR or ~/.cache/gpgpu_fx/cycles)")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=180)
    ap.add_argument("--samples", type=int, default=1024, help="Cycles samples a pixel (1024)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--float", action="store_true", help="32-bit float files instead of half")
    ap.add_argument("--threads", type=int, default=0, help="render threads (0: Blender's choice)")
    ap.add_argument("--noise", action="store_true",
                    help="render each file again with seed + 1 and print the AO pass's noise")
    ap.add_argument("--noise-largest", action="store_true",
                    help="as --noise, for each scene's largest AO distance only")
    ap.add_argument("--force", action="store_true", help="render files that exist again")
    ap.add_argument("--list", action="store_true", help="print the scenes and AO distances")
    a = ap.parse_args(argv)
    if a.list:
        for k, v in AO_DISTANCES.items():
            print(f"{k:9s} AO distances {', '.join(f'{d:g}' for d in v)}")
        return 0
    if a.out is None:
        from gpgpu_fx.scenes.cycles import cache_dir

        a.out = cache_dir()
    a.out.mkdir(parents=True, exist_ok=True)
    total = 0.0
    for name in a.scenes:
        for d in a.distances or AO_DISTANCES[name]:
            out = a.out / f"{name}_ao{d:g}.exr"
            kw = dict(width=a.width, height=a.height, samples=a.samples, half=not a.float,
                      threads=a.threads)
            if out.exists() and not a.force:
                print(f"{out.name}: exists (--force renders it again)")
            else:
                meta = render(name, d, out, seed=a.seed, **kw)
                total += meta["render_seconds"]
                print(f"{out.name}: {a.width}x{a.height}, {a.samples} spp, "
                      f"{meta['render_seconds']:.1f} s, {out.stat().st_size / 1e6:.2f} MB", flush=True)
            if a.noise or (a.noise_largest and d == max(a.distances or AO_DISTANCES[name])):
                twin = out.with_name(out.stem + "_seed2.exr")
                meta = render(name, d, twin, seed=a.seed + 1, **kw)
                total += meta["render_seconds"]
                fg, occ = _noise(out, twin)
                print(f"  AO pass noise (one render, RMS): {fg:.4f} over the foreground, "
                      f"{occ:.4f} where AO < 0.95", flush=True)
                twin.unlink()
                twin.with_suffix(".json").unlink()
    print(f"render time in all: {total:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
