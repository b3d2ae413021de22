"""The random analytic validation scenes: seeded, split into disjoint geometries, each kind
holding what it promises, truth in Cycles' convention (1 = open) and matching closed forms
(sphere on a plane; a long cylinder lying on the floor; a disc above a floor point)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gpgpu_fx.scenes import gbuffer as gb
from gpgpu_fx.scenes import random_scenes as rs


def _lowest(kind: int, q: dict) -> float:
    """The lowest y of a solid."""
    c = np.asarray(q["center"])
    if kind == gb.SPHERE:
        return c[1] - q["radius"]
    if kind == gb.BOX:
        return c[1] - np.abs(np.asarray(q["axes"])[:, 1]) @ np.asarray(q["half"])
    ay = abs(q["axis"][1])
    return c[1] - (ay * q["half_length"] + q["radius"] * math.sqrt(max(0.0, 1 - ay * ay)))


def test_layout_is_deterministic_and_splits_are_different_geometries():
    seen = set()
    for split in rs.SPLITS:
        for k in rs.KINDS:
            for i in range(3):
                a, b = rs.layout(k, i, split=split), rs.layout(k, i, split=split)
                assert repr(a) == repr(b)
                seen.add(repr(a.objects))
    assert len(seen) == 2 * len(rs.KINDS) * 3  # no two scenes share a geometry


def test_render_case_bit_identical():
    lay = rs.layout("mixed", 1)
    a = rs.render_case(lay, width=48, height=36, spp=16)
    b = rs.render_case(lay, width=48, height=36, spp=16)
    assert np.array_equal(a.truth, b.truth)
    assert np.array_equal(a.scene.position, b.scene.position, equal_nan=True)


@pytest.mark.parametrize("kind", rs.KINDS)
def test_ray_lengths_span_the_range(kind):
    ratios = [rs.layout(kind, i).ray_ratio for i in range(12)]
    lo, hi = rs.RAY_RATIO
    assert all(lo * 0.999 <= r <= hi * 1.001 for r in ratios)
    assert min(ratios) < 2 * lo and max(ratios) > hi / 2


def test_kinds_hold_their_features():
    for i in range(4):
        cl = rs.layout("clutter", i)
        solids = [(k, q) for k, q in cl.objects if k != gb.PLANE]
        assert solids and all(abs(_lowest(k, q)) < 1e-9 for k, q in solids)  # resting

        fl = rs.layout("floating", i)
        assert any(_lowest(k, q) > 0.04 * fl.size for k, q in fl.objects if k != gb.PLANE)

        th = rs.layout("thin", i)
        thin = [q for k, q in th.objects if k == gb.CYLINDER and q["radius"] <= 0.08 * th.size]
        assert len(thin) >= 4

        co = rs.layout("corner", i)
        assert sum(k == gb.PLANE for k, _ in co.objects) >= 3  # floor and two walls


@pytest.mark.parametrize("kind", rs.KINDS)
def test_camera_outside_solids_and_on_the_open_side_of_planes(kind):
    for i in range(3):
        lay = rs.layout(kind, i, split="fit")
        eye = np.asarray(lay.camera.eye)
        assert not any(rs._inside(o, eye, 0.0) for o in lay.objects)


@pytest.mark.parametrize("kind", rs.KINDS)
def test_truth_in_unit_range_background_open(kind):
    c = rs.render_case(rs.layout(kind, 0), width=64, height=48, spp=64)
    assert c.truth.shape == (48, 64) and c.truth.dtype == np.float32
    assert np.all((c.truth >= 0) & (c.truth <= 1))
    assert np.all(c.truth[~c.mask] == 1.0)
    assert np.array_equal(c.mask, np.isfinite(c.scene.depth))
    # something is occluded: every kind has contact or corners in view
    assert c.truth[c.mask].min() < 0.7


def test_sphere_on_plane_matches_closed_form():
    c = rs.sphere_on_plane_case(width=160, height=120, spp=1024)
    assert c.name == "sphere_on_plane_3.3x" and c.ray_len == pytest.approx(3.3)
    m = np.isfinite(c.closed_form)
    wp = c.scene.world_position
    x = np.hypot(wp[..., 0], wp[..., 2])
    assert m.sum() > 5000 and x[m].max() > 3.2  # the floor in reach is in view
    d = c.truth[m] - c.closed_form[m]
    # unbiased, and within the stratified estimate's noise (<= 0.5 / sqrt(spp) per pixel)
    assert abs(d.mean()) < 0.002
    assert np.sqrt(np.mean(d * d)) < 0.5 / math.sqrt(1024)
    # beyond reach the capped truth is more open than the infinite-ray form
    far = (c.scene.prim_id == 0) & (x > c.ray_len + 0.5)
    assert far.sum() > 100
    assert np.mean(c.truth[far] - gb.sphere_on_plane_ao(x[far], 1.0)) > 0


def test_lying_cylinder_closed_form():
    """Cosine-weighted occlusion of a floor point at distance x from the contact line of an
    infinite cylinder of radius r lying on it: r^2 / (x^2 + r^2) (the 2D view factor
    (1 - cos 2b) / 2, b = atan(r / x) the half-angle it subtends)."""
    r = 0.3
    objs = [gb.FLOOR, (gb.CYLINDER, dict(center=(0, r, 0), radius=r, half_length=60.0, axis=(0, 0, 1)))]
    sc = gb.render("cyl", objs, gb.Camera((2.0, 1.5, -1.0), (0.5, 0.0, 1.0), 50), 160, 120)
    wp = sc.world_position
    side = sc.prim_id == 1
    assert side.sum() > 1000
    np.testing.assert_allclose(np.hypot(wp[..., 0], wp[..., 1] - r)[side], r, atol=1e-5)
    floor = sc.prim_id == 0
    occ = 1 - gb.trace_ao(sc, math.inf, spp=1024, seed=3)  # AO is 1 = open
    d = (occ - r * r / (wp[..., 0] ** 2 + r * r))[floor]
    assert abs(d.mean()) < 0.002 and np.sqrt(np.mean(d * d)) < 0.01


def test_cylinder_cap_closed_form():
    """A flat disc (a short cylinder, axis vertical) of radius a with its underside at
    height h over a floor point on its axis occludes a^2 / (a^2 + h^2) (the coaxial disc's
    view factor): the kernel's cap test."""
    a, h, hl = 0.8, 0.5, 0.05
    cam = gb.Camera((3.0, 2.0, -3.0), (0.0, 0.3, 0.0), 50)
    sc = gb.render("disc", [(gb.CYLINDER, dict(center=(0, h + hl, 0), radius=a, half_length=hl,
                                                 axis=(0, 1, 0)))], cam, 32, 24)
    Rm, eye = cam.world_to_view()
    n = 4096  # the same floor point in every pixel: each pixel draws its own rays
    p = np.tile((Rm @ (np.zeros(3) - eye)).astype(np.float32), (1, n, 1))
    nv = np.tile((Rm @ np.array([0.0, 1.0, 0.0])).astype(np.float32), (1, n, 1))
    occ = 1 - gb.trace_ao(sc, math.inf, spp=64, seed=5, position=p, normal=nv)  # AO is 1 = open
    assert occ.mean() == pytest.approx(a * a / (a * a + h * h), abs=0.005)


def test_cases_cached_and_split():
    fit = rs.cases("fit", kinds=("thin",), per_kind=2, width=32, height=24, spp=16)
    val = rs.cases("validation", kinds=("thin",), per_kind=2, width=32, height=24, spp=16)
    assert [c.name for c in fit] == ["fit/thin-0", "fit/thin-1"]
    assert [c.name for c in val] == ["validation/thin-0", "validation/thin-1"]
    assert rs.cases("fit", kinds=("thin",), per_kind=2, width=32, height=24, spp=16)[0] is fit[0]


def test_unknown_kind_or_split():
    with pytest.raises(ValueError, match="kinds: clutter"):
        rs.layout("tori", 0)
    with pytest.raises(ValueError, match="splits: fit"):
        rs.layout("thin", 0, split="test")
