"""SSAO: stability where SSAO fails, kernel vs numpy reference, the camera fit and its axis
conventions, ray tracer vs closed forms, accuracy on scenes it was not fitted to, the
public parameter set and the tuning data file, helpers, CLI."""

from __future__ import annotations

import dataclasses
import inspect
import json
import math

import numpy as np
import pytest

from gpgpu_fx.effects import camera as cm
from gpgpu_fx.effects import gbuffer as gfx
from gpgpu_fx.effects import ssao as fx
from gpgpu_fx.quality import correlation, rmse
from gpgpu_fx.reference import ssao as ref
from gpgpu_fx.scenes import gbuffer as g

from .conftest import ROOT, SHARED_DATA, run_cli

BLENDER = SHARED_DATA / "blender"
W, H = 160, 120


@pytest.fixture(scope="module")
def scenes():
    return {s.name: s for s in g.all_scenes(W, H)}


def _params(tun: fx.Tuning) -> dict:
    """A tuning as the reference's ``params``."""
    return {k: v for k, v in dataclasses.asdict(tun).items() if k in ref.PARAMS}


def _close(got, want, frac: float = 0.01, coarse: float = 0.05, frac_coarse: float = 0.003):
    """Kernel vs reference: the kernel's angles and slice direction are polynomials and a
    float rounding can move a slab's end across a sector boundary, which changes that pixel
    by a sector's weight; all but a few pixels agree to 1e-3."""
    d = np.abs(np.asarray(got, np.float64) - want)
    assert np.isfinite(d).all()
    assert (d > 1e-3).mean() < frac, (d > 1e-3).mean()
    assert (d > coarse).mean() < frac_coarse, (d > coarse).mean()
    assert d.mean() < 1e-3


# -- stability ----------------------------------------------------------------------------
@pytest.mark.parametrize("tilt", [1.0, 5.0, 20.0, 45.0, 89.0])
def test_flat_plane_has_no_self_occlusion(tilt):
    sc = g.flat_plane(W, H, tilt)
    for blur in (0, 2):
        ao = fx.ssao(sc.position, sc.normal, radius=1.0, blur=blur)
        assert np.isfinite(ao).all()
        assert ao.min() > 1 - 1e-3  # AO 1 = open


def test_borders_no_darker_than_interior():
    sc = g.flat_plane(W, H, 30.0)
    ao = fx.ssao(sc.position, sc.normal, radius=2.0, intensity=3.0, blur=0)  # amplify any leak
    border = np.concatenate([ao[0], ao[-1], ao[:, 0], ao[:, -1]])
    assert border.min() >= ao[4:-4, 4:-4].min() - 1e-6


@pytest.mark.parametrize("bad", [np.nan, np.inf, 0.0, 1e10, -3.0])
def test_bad_depth_is_background_and_never_darkens(bad):
    sc = g.flat_plane(W, H, 30.0)
    pos = sc.position.copy()
    holes = np.zeros((H, W), bool)
    holes[40:60, 50:90] = True
    holes[:, :3] = True
    pos[holes, 2] = bad
    ao = fx.ssao(pos, sc.normal, radius=1.0, fov_y=sc.fov_y)
    assert np.isfinite(ao).all()
    assert (ao[holes] == 1).all()  # background is open
    assert ao.min() > 1 - 1e-3  # neighbours of the holes stay open
    # world-space path with a depth channel carrying the bad values
    z = sc.position[..., 2].copy()
    z[holes] = bad
    aw = fx.ssao(sc.world_position, sc.normal, depth=z, radius=1.0, fov_y=sc.fov_y)
    assert np.isfinite(aw).all() and (aw[holes] == 1).all()


def test_near_zero_depth_clamps_screen_radius(scenes):
    sc = scenes["box"]
    tiny = (sc.position * 1e-5).astype(np.float32)  # z -> 0: radius / z explodes
    a = fx.ssao(tiny, sc.normal, radius=1.0, fov_y=sc.fov_y, blur=0)
    b = fx.ssao(tiny, sc.normal, radius=10.0, fov_y=sc.fov_y, blur=0)
    assert np.isfinite(a).all() and np.isfinite(b).all()
    # both sample the clamped screen footprint; the occluders lie within either ray length
    assert a.min() < 0.9
    assert np.abs(a - b).mean() < 0.02


def test_same_seed_bit_identical(scenes):
    sc = scenes["sphere"]
    a = fx.ssao(sc.position, sc.normal, seed=5)
    b = fx.ssao(sc.position, sc.normal, seed=5)
    c = fx.ssao(sc.position, sc.normal, seed=6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_floating_object_casts_no_infinite_shadow():
    """The first failure mode of issue 14: a box floating above the floor, farther than
    the ray length. Behind it on screen the floor is open in truth, and a screen-space
    estimator that takes the box as infinitely thick darkens it; the thickness keeps the
    floor within a small error of the ray-traced AO."""
    objs = [g.FLOOR, (g.BOX, dict(center=(0, 1.6, 0), half=(0.5, 0.1, 0.5)))]
    sc = g.render("floating", objs, g.Camera((0.0, 2.2, -4.0), (0.0, 0.6, 1.0), 50.0), W, H)
    truth = g.trace_ao(sc, 1.0, spp=256, seed=3)
    ao = fx.ssao(sc.position, sc.normal, radius=1.0)
    floor = sc.prim_id == 0
    assert truth[floor].min() > 0.99  # nothing within reach of the floor
    assert (ao[floor] < 0.9).mean() < 0.01
    assert rmse(ao, truth, floor) < 0.03


# -- kernel vs reference -----------------------------------------------------------------
@pytest.mark.parametrize("opts", [
    dict(blur=0), dict(samples=4, blur=0), dict(samples=32, blur=0), dict(blur=3),
    dict(back=True, blur=0), dict(half_res=True), dict(fov=True, blur=0), dict(world=True),
    dict(samples=12, seed=7, blur=1), dict(bias=0.1, scale=0.5, blur=0),
    dict(intensity=1.5, samples=24, blur=0),
])
def test_kernel_matches_numpy_reference(opts, scenes):
    sc = scenes["box"]
    kw = dict(opts)
    pos, nrm = sc.position, sc.normal
    if kw.pop("back", False):
        kw["back_position"] = sc.back_position
    if kw.pop("fov", False):
        kw["fov_y"] = sc.fov_y
    if kw.pop("world", False):
        pos = np.nan_to_num(sc.world_position).astype(np.float32)
        nrm = (sc.normal @ g.Camera((2.5, 2.0, -5.0), (0.0, 0.5, 0.0)).world_to_view()[0]).astype(np.float32)
        kw["depth"] = np.where(sc.valid, sc.position[..., 2], np.inf).astype(np.float32)
    got = fx.ssao(pos, nrm, radius=1.0, **kw)
    rk = dict(kw)
    rk["blur_radius"] = rk.pop("blur", 2)
    want = ref.ssao(pos, nrm, radius=1.0, params=_params(fx.tuning(kw.get("samples", 16),
                                                                    "back_position" in kw)), **rk)
    assert got.dtype == np.float32 and got.shape == (H, W)
    _close(got, want)
    assert got.min() < 0.8  # the scene does occlude


@pytest.mark.parametrize("world", [False, True])
def test_kernel_matches_numpy_reference_on_curved_surfaces(world):
    """The box scene's faces are flat; here the thickness comes from a sphere's curvature
    (view space, and world space with depth, where the normal differences are rotated)."""
    sc = g.sphere_on_plane(W, H)
    pos, nrm, kw = sc.position, sc.normal, {}
    if world:
        pos = np.nan_to_num(sc.world_position).astype(np.float32)
        nrm = (sc.normal @ g.Camera((0.0, 3.2, -4.5), (0.0, 0.3, 0.0)).world_to_view()[0]).astype(np.float32)
        kw["depth"] = np.where(sc.valid, sc.position[..., 2], np.inf).astype(np.float32)
    got = fx.ssao(pos, nrm, radius=3.3, blur=0, **kw)
    _close(got, ref.ssao(pos, nrm, radius=3.3, params=_params(fx.tuning(16)), **kw))
    assert got.min() < 0.5  # the contact is dark


def test_curvature_thickness_is_a_spheres_chord():
    """With chord_k = 2 the curvature thickness of a sphere (doubly convex) is its chord
    along the view ray, 2 r n.V (the back-face buffer's exact depth), away from the
    outline; the floor is flat and gets the flat thickness."""
    from scipy.ndimage import binary_erosion

    sc = g.sphere_on_plane(W, H)
    cam = ref.camera(sc.position, None)
    z = ref.view_depth(sc.position, None, cam, 1e9)
    t = ref.curvature_thickness(z, ref.view_normals(sc.normal, cam), cam, 5.0, 0.0, 10.0, 7.0, 2.0, 10.0)
    inner = binary_erosion(sc.prim_id == 1, iterations=2)
    ratio = t[inner] / (ref.view_depth(sc.back_position, None, cam, 1e9) - z)[inner]
    lo, hi = np.percentile(ratio, [5, 95])
    assert 0.97 < lo and hi < 1.08
    assert (t[sc.prim_id == 0] == 7.0).all()


def test_singly_curved_surfaces_keep_the_normal_change_thickness():
    """A lying cylinder (one principal curvature zero) is not doubly convex: it keeps the
    thickness of the largest normal change per unit length, at least thick_k r (no
    direction bends faster than 1 / r), exactly as with the chord switched off; a sphere
    beside it gets the chord."""
    from scipy.ndimage import binary_erosion

    r = 0.5
    cyl = (g.CYLINDER, dict(center=(-0.9, r, 0.0), radius=r, half_length=1.5, axis=(0.0, 0.0, 1.0)))
    sph = (g.SPHERE, dict(center=(0.9, r, 0.0), radius=r))
    sc = g.render("cyl", [g.FLOOR, cyl, sph], g.Camera((0.0, 2.5, -4.0), (0.0, 0.3, 0.0), 50.0), W, H)
    cam = ref.camera(sc.position, None)
    z = ref.view_depth(sc.position, None, cam, 1e9)
    n = ref.view_normals(sc.normal, cam)
    t = ref.curvature_thickness(z, n, cam, 3.0, 0.0, 10.0, 7.0, 2.0, 10.0)
    t_off = ref.curvature_thickness(z, n, cam, 3.0, 0.0, 10.0, 7.0, 2.0, 1e-6)
    side = np.abs(sc.world_position[..., 2]) < 1.4  # not the flat end caps
    on_cyl = binary_erosion(sc.prim_id == 1, iterations=2) & side
    on_sph = binary_erosion(sc.prim_id == 2, iterations=2)
    assert on_cyl.sum() > 100 and on_sph.sum() > 100
    assert (t[on_cyl] == t_off[on_cyl]).mean() > 0.98
    assert np.percentile(t[on_cyl], 5) > 0.99 * 3.0 * r
    ratio = t[on_sph] / (ref.view_depth(sc.back_position, None, cam, 1e9) - z)[on_sph]
    lo, hi = np.percentile(ratio, [5, 95])
    assert 0.97 < lo and hi < 1.08


@pytest.mark.parametrize("tk", [dict(spacing=0.6, radius_mult=1.3, contrast=0.4),
                                dict(thick_k=1.0, thick_min=0.2, thick_max=0.3, mips=False),
                                dict(link=3.0, spacing=0.3), dict(link=0.0)])
def test_tuning_fields_act_as_the_reference_says(tk, scenes):
    sc = scenes["box"]
    tun = fx.tuning(16).replace(**tk)
    got = fx.ssao_tuned(sc.position, sc.normal, tun, radius=1.0, blur=0)
    _close(got, ref.ssao(sc.position, sc.normal, radius=1.0, params=_params(tun)))
    assert np.abs(got - fx.ssao(sc.position, sc.normal, radius=1.0, blur=0)).max() > 0.05


def test_odd_size_half_res_matches_reference():
    sc = g.box(101, 77)
    for kw in (dict(half_res=True, blur=0), dict(half_res=True, blur=2, back_position=sc.back_position)):
        got = fx.ssao(sc.position, sc.normal, **kw)
        rk = dict(kw)
        rk["blur_radius"] = rk.pop("blur")
        assert got.shape == (77, 101)
        _close(got, ref.ssao(sc.position, sc.normal, params=_params(fx.tuning(16, "back_position" in kw)), **rk))


def test_depth_levels_match_reference():
    # a screen radius of 100-300 px reads levels 1-2; the reference gathers them with its
    # own array code
    sc = g.box(320, 240)
    got = fx.ssao(sc.position, sc.normal, radius=3.0, blur=0)
    want = ref.ssao(sc.position, sc.normal, radius=3.0, params=_params(fx.tuning(16)))
    _close(got, want)
    flat = fx.ssao_tuned(sc.position, sc.normal, fx.tuning(16).replace(mips=False), radius=3.0, blur=0)
    assert np.abs(flat - got).max() > 0.01  # the levels are read (not the full-res path)


def test_depth_levels_keep_accuracy():
    sc = g.box(320, 240)
    truth = g.trace_ao(sc, 3.0, spp=64, seed=2)
    m = sc.valid
    a = fx.ssao(sc.position, sc.normal, radius=3.0)
    b = fx.ssao_tuned(sc.position, sc.normal, fx.tuning(16).replace(mips=False), radius=3.0)
    assert abs(rmse(a, truth, m) - rmse(b, truth, m)) < 0.005
    assert abs(correlation(a, truth, m) - correlation(b, truth, m)) < 0.01


@pytest.mark.parametrize("kw", [dict(radius=3.0), dict(radius=0.5, samples=8, half_res=True),
                                dict(radius=1.0, bias=0.1, scale=0.5)])
def test_eight_and_sixteen_lanes_give_the_same_ao(kw):
    # ssao_main computes 8 or 16 pixels per work-item (the device's native width); each
    # group of eight reads its own depth level, so the output does not depend on the width
    sc = g.box(203, 97)  # a width that is no multiple of either
    a8, a16 = (fx.ssao_tuned(sc.position, sc.normal, fx.tuning(kw.get("samples", 16)).replace(lanes=n),
                             blur=0, **kw) for n in (8, 16))
    assert (a8 < 0.99).mean() > 0.05  # the scene is occluded
    np.testing.assert_array_equal(a8, a16)


def test_bias_and_scale_only_lessen_occlusion(scenes):
    sc = scenes["box"]
    a0 = fx.ssao(sc.position, sc.normal, radius=1.0, blur=0)
    for kw in (dict(bias=0.5), dict(scale=4.0)):
        a1 = fx.ssao(sc.position, sc.normal, radius=1.0, blur=0, **kw)
        assert (a1 >= a0 - 1e-6).all()
        assert (1 - a1[sc.valid]).mean() < 0.95 * (1 - a0[sc.valid]).mean()


@pytest.mark.parametrize("name", ["corner", "box"])
def test_linking_only_adds_occlusion(name, scenes):
    # a link hides the sectors between two points that are one surface; it never opens one
    sc = scenes[name]
    tun = fx.tuning(16)
    assert tun.link > 0  # the calibrated effect links
    a0, a1 = (fx.ssao_tuned(sc.position, sc.normal, tun.replace(link=k), radius=1.0, blur=0)
              for k in (0.0, 4.0))
    assert (a1 <= a0 + 1e-6).all()
    assert (a1[sc.valid] < a0[sc.valid] - 0.02).mean() > 0.01


@pytest.mark.parametrize("seed", [0, 5])
def test_step_jitter_is_independent_of_the_slice_angle(seed):
    # each slice direction must see its steps at every distance: the joint histogram of the
    # two noise values over a frame is flat (it had empty bins when r2 was IGN at a shifted
    # pixel, r1 plus 0.5-0.7 of a turn)
    ys, xs = np.mgrid[0:180, 0:320].astype(np.float32)
    r1, r2 = ref.slice_noise(xs, ys, ref.noise_offsets(seed))
    hist, _, _ = np.histogram2d(r1.ravel(), r2.ravel(), bins=8, range=[[0, 1], [0, 1]])
    assert 0.85 * r1.size / 64 < hist.min() and hist.max() < 1.15 * r1.size / 64


def test_depth_levels_layout():
    lv = fx.depth_levels(101, 77, 300.0)  # offsets of 300 px: levels 1..3 (64, 128, 256)
    assert [(w, h) for _, w, h in lv] == [(101, 77), (51, 39), (26, 20), (13, 10)]
    assert [o for o, _, _ in lv] == [0, 101 * 77, 101 * 77 + 51 * 39, 101 * 77 + 51 * 39 + 26 * 20]
    assert fx.depth_levels(101, 77, 63.9) == [(0, 101, 77)]


# -- the camera and its conventions ---------------------------------------------------------
def _conventions(sc):
    """The scene's view-space G-buffer in the project's convention (x right, y down, +z),
    D3D's / Unity's (y up, +z) and OpenGL's / Blender's (y up, -z)."""
    d3d = np.array([1.0, -1.0, 1.0], np.float32)
    gl = np.array([1.0, -1.0, -1.0], np.float32)
    return {"project": (sc.position, sc.normal), "d3d": (sc.position * d3d, sc.normal * d3d),
            "opengl": (sc.position * gl, sc.normal * gl)}


@pytest.mark.parametrize("convention", ["d3d", "opengl", "world", "world_left_handed"])
def test_every_camera_convention_gives_the_same_ao(convention, scenes):
    """The bar of issue 15 item 8: one scene in the project's view space, in D3D's, in
    OpenGL's and in world space with depth gives the same AO within float error."""
    sc = scenes["box"]
    want = fx.ssao(sc.position, sc.normal, radius=1.0)
    if convention in ("d3d", "opengl"):
        pos, nrm = _conventions(sc)[convention]
        got = fx.ssao(pos, nrm, radius=1.0)
        np.testing.assert_allclose(got, want, atol=1e-5)  # axis flips are exact
        return
    Rm, _ = g.Camera((2.5, 2.0, -5.0), (0.0, 0.5, 0.0)).world_to_view()
    pos = np.nan_to_num(sc.world_position).astype(np.float32)
    nrm = (sc.normal @ Rm).astype(np.float32)
    if convention == "world_left_handed":  # Unity's world: z flipped
        flip = np.array([1.0, 1.0, -1.0], np.float32)
        pos, nrm = pos * flip, nrm * flip
    z = np.where(sc.valid, sc.position[..., 2], 0).astype(np.float32)
    got = fx.ssao(pos, nrm, depth=z, radius=1.0)
    _close(got, want)


def test_device_fit_recovers_each_convention(scenes):
    from gpgpu_fx.image import DeviceImage
    from gpgpu_fx.runtime import get_device

    dev = get_device()
    o = cm.cam_offsets()
    sc = scenes["sphere"]
    for name, (pos, _) in _conventions(sc).items():
        rec = cm.fit_camera_device(dev, DeviceImage.from_numpy(np.ascontiguousarray(pos), dev), None,
                                   cm.FAR_DEFAULT, None).to_numpy()[0]
        host = cm.fit_camera(pos, None)
        flips = {"project": (1, 1, 1), "d3d": (1, -1, 1), "opengl": (1, -1, -1)}[name]
        np.testing.assert_array_equal(np.diag(host.rot), flips)
        np.testing.assert_allclose(rec[o["CAM_ROT"]:o["CAM_ROT"] + 9].reshape(3, 3), host.rot, atol=0)
        np.testing.assert_allclose(rec[o["CAM_FULL"]:o["CAM_FULL"] + 4],
                                   (host.fx, host.fy, host.cx, host.cy), rtol=2e-5, atol=1e-3)
        assert rec[o["CAM_STATUS"]] == 1


def test_projection_derived_from_the_buffer(scenes):
    sc = scenes["sphere"]
    cam = cm.fit_camera(sc.position, None)
    f = (H / 2) / math.tan(math.radians(sc.fov_y) / 2)
    assert abs(cam.fx - f) < 1e-3 * f and abs(cam.fy - f) < 1e-3 * f
    assert abs(cam.cx - W / 2) < 0.05 and abs(cam.cy - H / 2) < 0.05
    valid = sc.valid
    assert abs(cm.focal_from_world_positions(sc.world_position, sc.position[..., 2], valid) - f) < 1e-3 * f


def test_device_camera_fit_matches_host_fit_in_world_space(scenes):
    from gpgpu_fx.image import DeviceImage
    from gpgpu_fx.runtime import get_device

    dev = get_device()
    o = cm.cam_offsets()
    up = lambda a: DeviceImage.from_numpy(np.ascontiguousarray(a), dev, zero_copy=False)  # noqa: E731
    sc = scenes["box"]
    Rm, eye = g.Camera((2.5, 2.0, -5.0), (0.0, 0.5, 0.0)).world_to_view()
    z = np.where(sc.valid, sc.position[..., 2], 0).astype(np.float32)
    got = cm.fit_camera_device(dev, up(np.nan_to_num(sc.world_position)), up(z), cm.FAR_DEFAULT,
                               None).to_numpy()[0]
    f = (H / 2) / math.tan(math.radians(sc.fov_y) / 2)
    assert abs(got[o["CAM_FULL"]] - f) < 1e-3 * f
    np.testing.assert_allclose(got[o["CAM_ROT"]:o["CAM_ROT"] + 9].reshape(3, 3), Rm, atol=1e-4)
    np.testing.assert_allclose(got[o["CAM_TRANS"]:o["CAM_TRANS"] + 3], -Rm @ eye, atol=1e-3)
    # a buffer without foreground: status 0 and AO 1 (open), where the host fit raises
    empty = np.full((H, W, 3), np.inf, np.float32)
    bad = cm.fit_camera_device(dev, up(empty), None, cm.FAR_DEFAULT, None).to_numpy()[0]
    assert bad[o["CAM_STATUS"]] == 0.0
    assert (fx.ssao(up(empty), up(sc.normal)).to_numpy() == 1).all()


@pytest.mark.parametrize("case", ["view", "world_half_back"])
def test_device_image_call_downloads_nothing(case, scenes, downloads):
    """DeviceImage in: the camera is fitted on the device (no pixel moves to the host, no
    blocking read stalls a pipeline's queue) and the result is the numpy call's, bit for
    bit (one code path)."""
    from gpgpu_fx.image import DeviceImage
    from gpgpu_fx.runtime import get_device

    dev = get_device()
    sc = scenes["box"]
    pos, nrm, kw = sc.position, sc.normal, {}
    if case.startswith("world"):
        Rm, _ = g.Camera((2.5, 2.0, -5.0), (0.0, 0.5, 0.0)).world_to_view()
        pos = np.nan_to_num(sc.world_position).astype(np.float32)
        nrm = (sc.normal @ Rm).astype(np.float32)
        bp = sc.back_position  # +inf where a ray leaves the scene: stays +inf in world space
        back = np.where(np.isfinite(bp).all(-1, keepdims=True), np.nan_to_num(bp) @ Rm, np.inf)
        kw.update(depth=np.where(sc.valid, sc.position[..., 2], 0).astype(np.float32), half_res=True,
                  blur=2, back_position=back.astype(np.float32))
    want = fx.ssao(pos, nrm, radius=1.0, **kw)
    up = lambda a: a if a is None or np.ndim(a) == 0 else DeviceImage.from_numpy(  # noqa: E731
        np.ascontiguousarray(a), dev, zero_copy=False)
    dargs = {k: up(v) if k in ("depth", "back_position") else v for k, v in kw.items()}
    P, N = up(pos), up(nrm)
    dev.finish()
    downloads.clear()
    out = fx.ssao(P, N, radius=1.0, **dargs)
    assert isinstance(out, DeviceImage) and downloads == []
    got = out.to_numpy()
    np.testing.assert_array_equal(got, want)
    assert got.min() < 0.9


# -- ray tracer vs closed forms ----------------------------------------------------------
@pytest.mark.parametrize("name,ray_len", [("sphere", np.inf), ("sphere", 3.3), ("wall", 1.0),
                                          ("wall", 2.5), ("corner", np.inf)])
def test_ray_tracer_matches_closed_forms(name, ray_len, scenes):
    sc = scenes[name]
    key = {"sphere": "sphere_on_plane", "wall": "wall", "corner": "corner"}[name]
    cf = sc.closed_form[key](ray_len)
    m = np.isfinite(cf)
    assert m.sum() > 1000
    rt = g.trace_ao(sc, ray_len, spp=256, seed=1)
    err = rt[m] - cf[m]
    # 256 stratified rays: Monte-Carlo noise ~0.01; no bias
    assert np.sqrt(np.mean(err**2)) < 0.015
    assert abs(err.mean()) < 0.003


def test_closed_form_values():
    assert g.corner_ao(90.0) == pytest.approx(0.5)
    assert g.wall_ao(0.0, 1.0) == pytest.approx(0.5)  # a 90-degree corner at the edge
    assert g.wall_ao(1.0, 1.0) == pytest.approx(1.0)  # AO: 1 = open
    assert g.sphere_on_plane_ao(0.0, 1.0) == pytest.approx(0.0)


# -- accuracy on scenes the calibration did not see ------------------------------------------
def _sphere_on_plane_rmse(w: int, h: int, r: float) -> tuple[float, float]:
    """RMSE and correlation against the closed form 1 - r^3 / (x^2 + r^2)^1.5 on the floor
    within reach, rays 3.3 times the sphere's radius (a scene the calibration never sees)."""
    sc = g.sphere_on_plane(w, h, r)
    cf = sc.closed_form["sphere_on_plane"](3.3 * r)
    m = np.isfinite(cf)
    ao = fx.ssao(sc.position, sc.normal, radius=3.3 * r)
    return rmse(ao, cf, m), correlation(ao, cf, m)


def test_sphere_on_a_plane_far_closer_than_before():
    """A guard, not the bar: within 0.055 at two scales and resolutions (the bar, 0.05, is
    the next test)."""
    for (w, h), r in (((160, 120), 1.0), ((320, 240), 0.25)):
        e, c = _sphere_on_plane_rmse(w, h, r)
        assert e <= 0.055 and c >= 0.93


def test_sphere_on_a_plane_bar():
    """Issue 14's bar: RMSE <= 0.05 against the closed form at every resolution, defaults."""
    for w, h in ((160, 120), (320, 240), (640, 480), (1280, 960)):
        assert _sphere_on_plane_rmse(w, h, 1.0)[0] <= 0.05


def test_a_wall_cut_by_the_image_edge_still_occludes_the_floor():
    """A step past the image's edge reads the edge pixel and carries the edge's plane on, so
    cropping the wall scene until only the wall's last rows stay at the top keeps most of the
    floor's occlusion beside that edge (steps off screen that hid nothing kept far less)."""
    sc = g.wall(W, H)
    full = fx.ssao(sc.position, sc.normal, radius=1.0, blur=0)
    r0 = 40  # the crop's first row: two or three rows of wall above the floor at the left
    crop = fx.ssao(sc.position[r0:], sc.normal[r0:], radius=1.0, blur=0)
    near = sc.prim_id[r0:] == 0
    near[10:] = False
    near[:, 40:] = False
    assert near.sum() > 100
    assert 1 - crop[near].mean() >= 0.7 * (1 - full[r0:][near].mean())


def test_sphere_just_before_a_wall_occludes_it():
    """A sphere as large as the ray length is doubly convex, so it gets its chord as its
    thickness and its hidden back half occludes the wall 0.25 behind it near the outline
    (ray-traced AO is much darker there than the threshold)."""
    from scipy.ndimage import distance_transform_edt

    from gpgpu_fx.pipeline.testdata import FOV_Y, gbuffer

    gb = gbuffer(90, 160, 1)
    ao = fx.ssao(gb[..., 4:7], gb[..., 7:10], depth=gb[..., 10], radius=1.0, fov_y=FOV_Y)
    dist = distance_transform_edt(gb[..., 6] > 7.2)
    assert 1 - ao[(dist >= 1) & (dist < 4)].mean() > 0.03


def _cycles(name):
    from gpgpu_fx.scenes import cycles

    p = BLENDER / f"{name}.exr"
    if not p.is_file():
        pytest.skip(f"{p} not present")
    return cycles.load(p)


def test_shared_blender_scene_correlates_with_cycles_ao():
    """Issue 15's bar: +0.93 or better against Cycles' AO pass itself (1 = open), defaults."""
    gb = _cycles("shared_gbuffer")
    ao = fx.ssao(gb.position, gb.normal, depth=gb.depth, radius=gb.ao_distance)
    assert correlation(ao, gb.ao, gb.mask) >= 0.93
    assert rmse(ao, gb.ao, gb.mask) < 0.08


def test_error_falls_with_samples_on_unseen_scenes():
    """8 > 16 > 32 samples in pooled RMSE over the validation Cycles scenes."""
    cases = [_cycles(n) for n in ("validation_stairs", "validation_table", "validation_knot")]
    errs = []
    for s in (8, 16, 32):
        a = np.concatenate([fx.ssao(c.position, c.normal, depth=c.depth, radius=c.ao_distance,
                                    samples=s)[c.mask] for c in cases])
        errs.append(rmse(a, np.concatenate([c.ao[c.mask] for c in cases])))
    assert errs[0] > errs[1] > errs[2]


def test_unseen_cycles_scenes_near_their_screen_space_ceiling():
    """Issue 14's Cycles bar on the shared validation scenes: correlation within 0.05 of
    the 256-ray screen march's best thickness (benchmarks/data/ceilings.json)."""
    from gpgpu_fx.scenes import cycles

    ceil = cycles.ceilings(ROOT / "benchmarks" / "data" / "ceilings.json")
    names = [n for n in ("validation_stairs", "validation_table", "validation_knot") if n in ceil]
    if not names:
        pytest.skip("no ceilings measured (benchmarks/ssao_ceiling.py --cycles)")
    gaps = []
    for n in names:
        c = _cycles(n)
        ao = fx.ssao(c.position, c.normal, depth=c.depth, radius=c.ao_distance)
        gaps.append(ceil[n]["correlation"] - correlation(ao, c.ao, c.mask))
    assert max(gaps) <= 0.05


# -- the public parameter set and the tuning -------------------------------------------------
PUBLIC = ["samples", "radius", "depth", "fov_y", "back_position", "blur", "half_res", "quality",
          "error_budget", "seed", "intensity", "scale", "bias", "device"]


def test_public_signature_is_small_and_keyword_only():
    sig = inspect.signature(fx.ssao)
    names = list(sig.parameters)
    assert names[:2] == ["position", "normal"]
    assert names[2:] == PUBLIC
    assert all(sig.parameters[n].kind is inspect.Parameter.KEYWORD_ONLY for n in PUBLIC)


def test_registered_for_pipelines_with_the_public_set_only():
    from gpgpu_fx.registry import get

    s = get("ssao")
    assert s.inputs == ("position", "normal") and s.optional_inputs == ("depth", "back_position")
    assert sorted(s.params) == sorted(set(PUBLIC) - {"depth", "back_position", "device"})
    assert get("composite_ao").inputs == ("color", "ao")
    assert get("position_from_depth").inputs == ("depth",)


def test_tuning_data_file_covers_every_count():
    data = fx.tuning_table()
    assert set(data["front"]) == {str(s) for s in range(4, 33, 4)}
    assert "16" in data["back"]
    for row in list(data["front"].values()) + list(data["back"].values()):
        assert set(row) == set(fx.Tuning.FITTED)
    assert "command" in data["about"]
    # the package's file is the one the effect reads
    path = ROOT / "gpgpu_fx" / "effects" / fx.TUNING_FILE
    if path.is_file():
        assert json.loads(path.read_text()) == data


def test_bad_parameters_are_usage_errors(scenes):
    from gpgpu_fx.errors import UsageError

    sc = scenes["sphere"]
    for kw in (dict(samples=6), dict(samples=36), dict(radius=0.0), dict(blur=-1), dict(quality="best"),
               dict(intensity=-1.0), dict(scale=-0.5), dict(bias=1.5)):
        with pytest.raises(UsageError):
            fx.ssao(sc.position, sc.normal, **kw)
    with pytest.raises(TypeError):
        fx.ssao(sc.position, sc.normal, 16)  # keyword-only
    with pytest.raises(UsageError):
        fx.ssao_tuned(sc.position, sc.normal, fx.tuning(16).replace(thick_min=2.0, thick_max=1.0))


def test_quality_auto_meets_budget(scenes):
    sc = scenes["sphere"]
    pick = fx.auto_quality(sc.position, sc.normal, radius=1.0, error_budget=0.03)
    assert pick["estimated_rmse"] <= 0.03
    tight = fx.auto_quality(sc.position, sc.normal, radius=1.0, error_budget=0.005)
    assert fx._setting_cost(tight) >= fx._setting_cost(pick)
    ao = fx.ssao(sc.position, sc.normal, radius=1.0, quality="auto", error_budget=0.03)
    assert ao.shape == (H, W) and np.isfinite(ao).all()
    # the estimate is honest: the pick's error against 32 samples on the full frame is
    # near the estimate made on the small copy
    full = fx.ssao(sc.position, sc.normal, radius=1.0, samples=pick["samples"],
                   half_res=pick["half_res"], blur=pick["blur"])
    ref32 = fx.ssao(sc.position, sc.normal, radius=1.0, samples=32)
    assert rmse(full, ref32, sc.valid) <= 0.03 + 0.015


@pytest.mark.parametrize("budget", [float("nan"), float("inf"), 0.0, -0.01])
def test_error_budget_must_be_a_finite_positive_rmse(budget, scenes):
    from gpgpu_fx.errors import UsageError

    sc = scenes["box"]
    with pytest.raises(UsageError, match="error_budget"):
        fx.ssao(sc.position, sc.normal, quality="auto", error_budget=budget)
    with pytest.raises(UsageError, match="error_budget"):
        fx.ssao(sc.position, sc.normal, error_budget=budget)


def test_quality_auto_on_device_images_reads_back_only_the_small_copy(scenes, monkeypatch):
    from gpgpu_fx.image import DeviceImage

    sc = scenes["box"]
    want = fx.auto_quality(sc.position, sc.normal, radius=1.0, error_budget=0.03)
    P, N = DeviceImage.from_numpy(sc.position), DeviceImage.from_numpy(sc.normal)
    shapes, real = [], DeviceImage.to_numpy
    monkeypatch.setattr(DeviceImage, "to_numpy", lambda self: shapes.append(self.shape) or real(self))
    got = fx.auto_quality(P, N, radius=1.0, error_budget=0.03)
    monkeypatch.undo()
    assert got == want  # the device copy is the numpy slice, bit for bit
    k = got["k"]
    assert k >= 2 and shapes and all(s[0] <= -(-H // k) and s[1] <= -(-W // k) for s in shapes)


# -- helpers ------------------------------------------------------------------------------
@pytest.mark.parametrize("radial", [False, True])
def test_position_from_depth_round_trip(radial, scenes):
    sc = scenes["sphere"]
    depth = np.linalg.norm(sc.position, axis=-1) if radial else sc.position[..., 2]
    p = gfx.position_from_depth(depth.astype(np.float32), fov_y=sc.fov_y, radial=radial)
    np.testing.assert_allclose(p, sc.position, rtol=2e-5, atol=2e-5)
    pn = gfx.position_from_depth((-depth).astype(np.float32), fov_y=sc.fov_y, radial=radial, convention="-z")
    np.testing.assert_allclose(pn, p, rtol=1e-6, atol=1e-6)


def test_normals_from_position(scenes):
    sc = scenes["box"]
    n = gfx.normals_from_position(sc.position)
    ok = sc.valid & (np.einsum("hwc,hwc->hw", n, sc.normal) > 0)
    assert ok.mean() > 0.95 * sc.valid.mean()
    assert np.median(np.einsum("hwc,hwc->hw", n, sc.normal)[sc.valid]) > 0.9999
    assert (n[~sc.valid] == 0).all()


def test_composite_ao():
    rng = np.random.default_rng(0)
    col = rng.random((8, 9, 4)).astype(np.float32)
    ao = rng.random((8, 9)).astype(np.float32)
    out = gfx.composite_ao(col, ao)
    np.testing.assert_allclose(out[..., :3], col[..., :3] * ao[..., None], rtol=1e-6)
    np.testing.assert_array_equal(out[..., 3], col[..., 3])


# -- CLI ------------------------------------------------------------------------------------
def test_cli_blender_add_channel(tmp_path):
    src = BLENDER / "shared_gbuffer.exr"
    if not src.is_file():
        pytest.skip("shared Blender G-buffer not present")
    from gpgpu_fx.io import image_info, read_image

    out = tmp_path / "copy.exr"
    assert run_cli("ssao", str(src), "-o", str(out), "--add-channel").returncode == 0
    s, d = image_info(src), image_info(out)
    assert [p.channels for p in d.parts[:-1]] == [p.channels for p in s.parts]
    assert d.parts[-1].channels == ["ViewLayer.SSAO.Y"]
    ao = np.asarray(read_image(out, "ViewLayer.SSAO.Y"))
    assert np.isfinite(ao).all() and 0 <= ao.min() and ao.max() <= 1
    assert run_cli("ssao", str(tmp_path / "missing.exr"), "-o", str(tmp_path / "x.exr")).returncode == 1


@pytest.mark.parametrize("names", [("P", "N", None), ("position", "normal", None), ("P", "N", "Z")])
def test_cli_detects_channel_names(names, tmp_path, scenes):
    from gpgpu_fx.io import read_image, write_image

    sc = scenes["box"]
    pn, nn, zn = names
    pos = np.nan_to_num(sc.position, posinf=0.0).astype(np.float32)
    arrs, chans = [pos, sc.normal], [f"{pn}.{c}" for c in "XYZ"] + [f"{nn}.{c}" for c in "XYZ"]
    if zn:  # a depth channel: P/N are then read as world-space
        Rm, _ = g.Camera((2.5, 2.0, -5.0), (0.0, 0.5, 0.0)).world_to_view()
        arrs = [np.nan_to_num(sc.world_position).astype(np.float32), (sc.normal @ Rm).astype(np.float32),
                np.where(sc.valid, sc.position[..., 2], 0).astype(np.float32)[..., None]]
        chans.append(zn)
    src = tmp_path / "gbuf.exr"
    write_image(src, np.concatenate(arrs, axis=2), channels=chans)
    out = tmp_path / "ao.exr"
    assert run_cli("ssao", str(src), "-o", str(out)).returncode == 0
    got = np.asarray(read_image(out))
    got = got[..., 0] if got.ndim == 3 else got
    want = fx.ssao(pos, sc.normal, radius=1.0)
    _close(got, want)
    # flags override detection: a wrong layer name is a one-line channel error (exit 1)
    assert run_cli("ssao", str(src), "-o", str(out), "--position", "nosuch").returncode == 1


def test_calibration_pools_only_the_random_scenes():
    """The analytic bar pools the random scenes; the sphere on a plane has its own bar and
    would dilute the pool with its large, mostly easy floor."""
    from gpgpu_fx import calibrate as cal

    sc = g.box(48, 36)

    def mk(name, level):
        truth = np.full(sc.valid.shape, level, np.float32)
        return cal.Case(name, "analytic", sc.position, sc.normal, None, 1.0, truth, sc.valid)

    cases = [mk("validation/box-0", 0.8), mk("sphere_on_plane_3.3x", 0.1)]
    e = cal.score(cases, fx.tuning(8), 8)
    assert e["sphere_on_plane_3.3x"]["rmse"] > e["validation/box-0"]["rmse"] + 0.1
    assert e["analytic pooled"]["rmse"] == pytest.approx(e["validation/box-0"]["rmse"], rel=1e-6)
    # under a random scene's name the same case enters the pool
    e2 = cal.score([cases[0], mk("validation/box-1", 0.1)], fx.tuning(8), 8)
    assert e2["analytic pooled"]["rmse"] > e["validation/box-0"]["rmse"] + 0.05
