"""SSAO: stability where SSAO fails, kernel vs numpy reference, ray tracer vs closed
forms, calibrated accuracy, helpers, CLI."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gpgpu_fx.effects import ssao as fx
from gpgpu_fx.quality import correlation, rmse
from gpgpu_fx.reference import ssao as ref
from gpgpu_fx.scenes import gbuffer as g

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
BLENDER = DATA / "blender" / "shared_gbuffer.exr"
W, H = 160, 120


@pytest.fixture(scope="module")
def scenes():
    return {s.name: s for s in g.all_scenes(W, H)}


# -- stability ----------------------------------------------------------------------------
@pytest.mark.parametrize("estimator", ["article", "slice"])
@pytest.mark.parametrize("tilt", [1.0, 5.0, 20.0, 45.0, 89.0])
def test_flat_plane_has_no_self_occlusion(tilt, estimator):
    sc = g.flat_plane(W, H, tilt)
    ao = fx.ssao(sc.position, sc.normal, radius=1.0, estimator=estimator)
    assert np.isfinite(ao).all()
    assert ao.max() < 1e-3


def test_borders_no_darker_than_interior():
    sc = g.flat_plane(W, H, 30.0)
    ao = fx.ssao(sc.position, sc.normal, radius=2.0, intensity=50.0)  # amplify any leak
    border = np.concatenate([ao[0], ao[-1], ao[:, 0], ao[:, -1]])
    assert border.max() <= ao[4:-4, 4:-4].max() + 1e-6


@pytest.mark.parametrize("bad", [np.nan, np.inf, 0.0, 1e10, -3.0])
def test_bad_depth_is_background_and_never_darkens(bad, scenes):
    sc = g.flat_plane(W, H, 30.0)
    pos = sc.position.copy()
    holes = np.zeros((H, W), bool)
    holes[40:60, 50:90] = True
    holes[:, :3] = True
    pos[holes, 2] = bad
    ao = fx.ssao(pos, sc.normal, radius=1.0, fov_y=sc.fov_y)
    assert np.isfinite(ao).all()
    assert (ao[holes] == 0).all()
    assert ao.max() < 1e-3  # neighbours of the holes stay open
    # world-space path with a depth channel carrying the bad values
    z = sc.position[..., 2].copy()
    z[holes] = bad
    aw = fx.ssao(sc.world_position, g.flat_plane(W, H, 30.0).normal, depth=z, radius=1.0,
                 fov_y=sc.fov_y)
    assert np.isfinite(aw).all() and (aw[holes] == 0).all()


def test_near_zero_depth_clamps_screen_radius(scenes):
    sc = scenes["box"]
    tiny = (sc.position * 1e-5).astype(np.float32)  # z -> 0: radius / z explodes
    # the falloffs and the distance window (per radius) off, so only the screen radius
    # could differ
    off = dict(scale=0.0, cutoff=0.0)
    a = fx.ssao(tiny, sc.normal, radius=1.0, fov_y=sc.fov_y, **off)
    b = fx.ssao(tiny, sc.normal, radius=1e6, fov_y=sc.fov_y, **off)
    assert np.isfinite(a).all()
    np.testing.assert_array_equal(a, b)  # both sit at the max_radius_px clamp
    c = fx.ssao(tiny, sc.normal, radius=1.0, fov_y=sc.fov_y, max_radius_px=3.0, **off)
    assert not np.array_equal(a, c)


def test_halo_width_at_depth_discontinuity(scenes):
    """The box before the wall: SSAO darkens the wall around the box silhouette where
    ray-traced AO is open (the known failure). The halo is measured and bounded by the
    screen radius of the sample pattern at the wall's depth."""
    from scipy.ndimage import distance_transform_edt

    sc = scenes["box"]
    rt = g.trace_ao(sc, 1.0, spp=64, seed=3)
    ao = fx.ssao(sc.position, sc.normal, radius=1.0)
    wall = sc.prim_id == 3
    boxes = (sc.prim_id == 1) | (sc.prim_id == 2)
    dist = distance_transform_edt(~boxes)
    # wall pixels more than R above the floor (truth: only the boxes can occlude them)
    # that SSAO makes darker than the ray-traced AO by 0.05 or more
    halo = wall & (sc.world_position[..., 1] > 1.0) & (ao - rt > 0.05)
    assert halo.any()  # the failure exists and is measured, not hidden
    width = dist[halo].max()
    assert width >= 2
    # it reaches no farther than the sample pattern: 1.125 x the screen radius at that z
    f = (H / 2) / math.tan(math.radians(sc.fov_y) / 2)
    reach = 1.125 * fx.calibrated(16)["radius_mult"] * f / sc.position[..., 2][halo]
    assert (dist[halo] <= reach + 1.5).all()
    # and the depth-aware blur does not widen it
    ab = fx.ssao(sc.position, sc.normal, radius=1.0, blur=2)
    hb = wall & (sc.world_position[..., 1] > 1.0) & (ab - rt > 0.05)
    assert dist[hb].max() <= width + 1.5


def test_same_seed_bit_identical(scenes):
    sc = scenes["sphere"]
    a = fx.ssao(sc.position, sc.normal, seed=5, blur=2)
    b = fx.ssao(sc.position, sc.normal, seed=5, blur=2)
    c = fx.ssao(sc.position, sc.normal, seed=6, blur=2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


# -- kernel vs reference -----------------------------------------------------------------
@pytest.mark.parametrize("opts", [
    dict(), dict(samples=4), dict(samples=32), dict(blur=3), dict(back=True),
    dict(half_res=True), dict(lod=True), dict(fov=True), dict(world=True), dict(samples=12, lod=True),
    dict(cutoff=0.0), dict(cutoff=0.5, half_res=True, blur=1), dict(pattern="tangent"),
    dict(samples=24, contrast=-0.5, falloff=1.0),
    dict(samples=20, radius_power=1.5, back=True, falloff=0.2),
    dict(estimator="slice"), dict(estimator="slice", samples=12, lod=True, back=True),
    dict(estimator="slice", half_res=True, pattern="tangent", samples=28, world=True),
    dict(estimator="slice", scale=0.5, bias=0.1), dict(estimator="article"),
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
        Rm, eye = g.Camera((2.5, 2.0, -5.0), (0.0, 0.5, 0.0)).world_to_view()
        pos = np.nan_to_num(sc.world_position).astype(np.float32)
        nrm = (sc.normal @ Rm).astype(np.float32)
        kw["depth"] = np.where(sc.valid, sc.position[..., 2], np.inf).astype(np.float32)
    got = fx.ssao(pos, nrm, radius=1.0, **kw)
    rk = dict(kw)
    rk["blur_radius"] = rk.pop("blur", 0)
    want = ref.ssao(pos, nrm, radius=1.0, **rk)
    assert got.dtype == np.float32 and got.shape == (H, W)
    assert np.abs(got - want).max() < 1e-5
    assert got.max() > 0.1  # the scene does occlude


def test_odd_size_half_res_matches_reference():
    sc = g.box(101, 77)
    for kw in (dict(half_res=True), dict(half_res=True, blur=2, back_position=sc.back_position)):
        got = fx.ssao(sc.position, sc.normal, **kw)
        rk = dict(kw)
        rk["blur_radius"] = rk.pop("blur", 0)
        assert got.shape == (77, 101)
        assert np.abs(got - ref.ssao(sc.position, sc.normal, **rk)).max() < 1e-5


@pytest.mark.parametrize("estimator", ["slice", "article"])
def test_bias_and_scale_only_lessen_occlusion(estimator, scenes):
    """The article's bias (samples within it of the tangent plane do not occlude) and
    scale (weight 1 / (1 + d scale)) act in both estimators, and only ever take occlusion
    away (contrast 0 keeps the output linear in each sample's weight)."""
    sc = scenes["box"]
    base = dict(radius=1.0, estimator=estimator, contrast=0.0)
    a0 = fx.ssao(sc.position, sc.normal, **base, scale=0.0, bias=0.0)
    for kw in (dict(scale=0.0, bias=0.5), dict(scale=1.0, bias=0.0)):
        a1 = fx.ssao(sc.position, sc.normal, **base, **kw)
        assert (a1 <= a0 + 1e-6).all()
        assert a1[sc.valid].mean() < 0.95 * a0[sc.valid].mean()


def test_depth_levels_layout():
    lv = fx.depth_levels(101, 77, 300.0)  # offsets of 300 px: levels 1..3 (64, 128, 256)
    assert [(w, h) for _, w, h in lv] == [(101, 77), (51, 39), (26, 20), (13, 10)]
    assert [o for o, _, _ in lv] == [0, 101 * 77, 101 * 77 + 51 * 39, 101 * 77 + 51 * 39 + 26 * 20]
    assert fx.depth_levels(101, 77, 63.9) == [(0, 101, 77)]  # under 2^(MIP_Q+1): full res only


@pytest.mark.parametrize("kw", [dict(), dict(back=True), dict(half_res=True), dict(samples=8, lod=True),
                                dict(estimator="slice"), dict(estimator="slice", back=True)])
def test_depth_levels_match_reference(kw):
    # a screen radius of ~100-300 px reads levels 1-3; the reference gathers them with its
    # own array code. Float contraction (fma) in the kernel can move a sample that sits
    # within an ulp of a grid cell's edge to the next cell, which changes that pixel by one
    # sample's term: all but a few pixels in 10^4 agree to float precision.
    sc = g.box(320, 240)
    kw = dict(kw)
    if kw.pop("back", False):
        kw["back_position"] = sc.back_position
    kw["max_radius_px"] = 320  # (half_res: 160 px on the half-size level)
    got = fx.ssao(sc.position, sc.normal, radius=3.0, **kw)
    want = ref.ssao(sc.position, sc.normal, radius=3.0, **kw)
    off = np.abs(got - want) > 1e-5
    assert off.mean() < 2e-4 and np.abs(got - want).max() < 0.1
    flat = fx.ssao(sc.position, sc.normal, radius=3.0, mips=False, **kw)
    assert np.abs(flat - got).max() > 0.01  # the levels are read (not the full-res path)


def test_depth_levels_keep_accuracy():
    # the snap to a level's grid changes which pixels are sampled, not how well SSAO
    # matches ray-traced AO (box scene, radius ~150-300 px on screen)
    sc = g.box(320, 240)
    truth = g.trace_ao(sc, 3.0, spp=64, seed=2)
    m = sc.valid
    a = fx.ssao(sc.position, sc.normal, radius=3.0)
    b = fx.ssao(sc.position, sc.normal, radius=3.0, mips=False)
    assert abs(rmse(a, truth, m) - rmse(b, truth, m)) < 0.003
    assert abs(correlation(a, truth, m) - correlation(b, truth, m)) < 0.005


def test_world_space_equals_view_space(scenes):
    sc = scenes["box"]
    Rm, _ = g.Camera((2.5, 2.0, -5.0), (0.0, 0.5, 0.0)).world_to_view()
    view = fx.ssao(sc.position, sc.normal, radius=1.0)
    world = fx.ssao(np.nan_to_num(sc.world_position), (sc.normal @ Rm).astype(np.float32),
                    depth=np.where(sc.valid, sc.position[..., 2], 0).astype(np.float32), radius=1.0)
    assert np.abs(view - world).max() < 2e-3


def test_projection_derived_from_the_buffer(scenes):
    sc = scenes["sphere"]
    fx_, fy_, cx, cy = fx.focal_from_view_positions(sc.position, sc.valid)
    f = (H / 2) / math.tan(math.radians(sc.fov_y) / 2)
    assert abs(fx_ - f) < 1e-3 * f and abs(fy_ - f) < 1e-3 * f
    assert abs(cx - W / 2) < 0.05 and abs(cy - H / 2) < 0.05
    fw = fx.focal_from_world_positions(sc.world_position, sc.position[..., 2], sc.valid)
    assert abs(fw - f) < 1e-3 * f


@pytest.mark.parametrize("case", ["view", "view_fov_lod", "world", "world_fov_half_back"])
def test_device_image_call_downloads_nothing(case, scenes, monkeypatch):
    """DeviceImage in: the camera is fitted on the device (no pixel moves to the host, no
    blocking read stalls a pipeline's queue) and the result is the numpy call's, bit for
    bit (one code path)."""
    import pyopencl as cl

    from gpgpu_fx.image import DeviceImage
    from gpgpu_fx.runtime import get_device

    dev = get_device()
    sc = scenes["box"]
    pos, nrm, kw = sc.position, sc.normal, {}
    if case.startswith("world"):
        Rm, _ = g.Camera((2.5, 2.0, -5.0), (0.0, 0.5, 0.0)).world_to_view()
        pos = np.nan_to_num(sc.world_position).astype(np.float32)
        nrm = (sc.normal @ Rm).astype(np.float32)
        kw["depth"] = np.where(sc.valid, sc.position[..., 2], 0).astype(np.float32)
    if "fov" in case:
        kw["fov_y"] = sc.fov_y
    if "lod" in case:
        kw["lod"] = True
    if "half" in case:
        kw.update(half_res=True, blur=2, back_position=sc.back_position if case.startswith("view")
                  else None)
    want = fx.ssao(pos, nrm, radius=1.0, **kw)
    up = lambda a: a if a is None or np.ndim(a) == 0 else DeviceImage.from_numpy(  # noqa: E731
        np.ascontiguousarray(a), dev, zero_copy=False)
    dargs = {k: up(v) if k in ("depth", "back_position") else v for k, v in kw.items()}
    P, N = up(pos), up(nrm)
    dev.finish()
    moved = []
    real_copy, real_map, real_dl = cl.enqueue_copy, cl.enqueue_map_buffer, DeviceImage.to_numpy

    def copy(queue, dest, src, **k):
        if isinstance(dest, np.ndarray):
            moved.append(("copy", dest.nbytes))
        return real_copy(queue, dest, src, **k)

    monkeypatch.setattr(cl, "enqueue_copy", copy)
    monkeypatch.setattr(cl, "enqueue_map_buffer", lambda *a, **k: moved.append("map") or real_map(*a, **k))
    monkeypatch.setattr(DeviceImage, "to_numpy", lambda self: moved.append("to_numpy") or real_dl(self))
    out = fx.ssao(P, N, radius=1.0, **dargs)
    assert isinstance(out, DeviceImage) and moved == []
    monkeypatch.undo()
    got = out.to_numpy()
    np.testing.assert_array_equal(got, want)
    assert got.max() > 0.1


def test_device_camera_fit_matches_host_fit(scenes):
    from gpgpu_fx.image import DeviceImage
    from gpgpu_fx.runtime import get_device

    dev = get_device()
    up = lambda a: DeviceImage.from_numpy(np.ascontiguousarray(a), dev, zero_copy=False)  # noqa: E731
    for name in ("sphere", "corner"):
        sc = scenes[name]
        host = fx.camera_record(fx.fit_camera(sc.position, None, fx.FAR_DEFAULT, None), 0.0)
        got = fx.fit_camera_device(dev, up(sc.position), None, fx.FAR_DEFAULT, None).to_numpy()[0]
        np.testing.assert_allclose(got[12:20], host[12:20], rtol=2e-5, atol=1e-4)
        assert got[21] == 1.0
    sc = scenes["box"]
    Rm, eye = g.Camera((2.5, 2.0, -5.0), (0.0, 0.5, 0.0)).world_to_view()
    z = np.where(sc.valid, sc.position[..., 2], 0).astype(np.float32)
    got = fx.fit_camera_device(dev, up(np.nan_to_num(sc.world_position)), up(z), fx.FAR_DEFAULT,
                               None).to_numpy()[0]
    f = (H / 2) / math.tan(math.radians(sc.fov_y) / 2)
    assert abs(got[12] - f) < 1e-3 * f
    np.testing.assert_allclose(got[:9].reshape(3, 3), Rm, atol=1e-4)  # the true camera
    np.testing.assert_allclose(got[9:12], -Rm @ eye, atol=1e-3)
    # a buffer without foreground: status 0 and open occlusion, where the host fit raises
    empty = np.full((H, W, 3), np.inf, np.float32)
    bad = fx.fit_camera_device(dev, up(empty), None, fx.FAR_DEFAULT, None).to_numpy()[0]
    assert bad[21] == 0.0
    assert (fx.ssao(up(empty), up(sc.normal)).to_numpy() == 0).all()


# -- ray tracer vs closed forms ----------------------------------------------------------
@pytest.mark.parametrize("name,ray_len", [("sphere", np.inf), ("wall", 1.0), ("wall", 2.5), ("corner", np.inf)])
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


def test_corner_closed_form_values():
    assert g.corner_ao(90.0) == pytest.approx(0.5)
    assert g.wall_ao(0.0, 1.0) == pytest.approx(0.5)  # a 90-degree corner at the edge
    assert g.wall_ao(1.0, 1.0) == pytest.approx(0.0)
    assert g.sphere_on_plane_ao(0.0, 1.0) == pytest.approx(1.0)


# -- calibrated accuracy -----------------------------------------------------------------
@pytest.fixture(scope="module")
def calib_data():
    from gpgpu_fx import calibrate

    return calibrate.dataset()


@pytest.fixture(scope="module")
def holdout_data():
    from gpgpu_fx import calibrate

    return calibrate.holdout()


@pytest.mark.parametrize("estimator", ["slice", "article"])
def test_calibrated_defaults_reach_their_recorded_error(estimator, calib_data, holdout_data):
    from gpgpu_fx import calibrate

    rec = fx.SLICE_CALIBRATION if estimator == "slice" else fx.CALIBRATION
    for data, key in ((calib_data, ""), (holdout_data, "holdout_")):
        e = calibrate.evaluate(dict(estimator=estimator), 16, data)
        for k, v in rec[key + "rmse"].items():
            assert e[k]["rmse"] == pytest.approx(v, abs=2e-3)
        for k, v in rec[key + "correlation"].items():
            assert e[k]["correlation"] == pytest.approx(v, abs=2e-3)


def test_default_estimator_is_the_slice_integral(holdout_data):
    """The default is the more accurate estimator: pooled held-out RMSE more than 0.01
    under the article's sum."""
    from gpgpu_fx import calibrate

    assert fx.DEFAULT_ESTIMATOR == "slice"
    np.testing.assert_array_equal(*(calibrate.evaluate(kw, 16, holdout_data)["all"]["rmse"]
                                    for kw in ({}, dict(estimator="slice"))))
    art = calibrate.evaluate(dict(estimator="article"), 16, holdout_data)["all"]["rmse"]
    assert calibrate.evaluate({}, 16, holdout_data)["all"]["rmse"] < art - 0.01


@pytest.mark.parametrize("estimator", ["slice", "article"])
def test_error_falls_with_samples(estimator, holdout_data):
    """On the held-out set: 8 -> 16 -> 24 -> 32 (24 was worse than 16 with the fixed
    45-degree partner set and one parameter set for all counts)."""
    from gpgpu_fx import calibrate

    errs = [calibrate.evaluate(dict(estimator=estimator), s, holdout_data)["all"]["rmse"]
            for s in (8, 16, 24, 32)]
    assert errs[0] > errs[1] > errs[2] > errs[3]


@pytest.mark.parametrize("iterations", range(1, 9))
def test_sample_directions_balanced_for_every_count(iterations):
    """Base vectors and their partners: 2 x iterations unit directions evenly spaced (the
    article's 4 + 45-degree partners at 16 samples), and for even counts every even
    prefix (what LOD keeps) is made of opposite pairs."""
    d, turn = fx.base_directions(iterations)
    assert d.shape == (iterations, 2)
    ang = np.arctan2(d[:, 1], d[:, 0])
    allang = np.sort(np.mod(np.concatenate([ang, ang + turn]), 2 * np.pi))
    gaps = np.diff(np.concatenate([allang, allang[:1] + 2 * np.pi]))
    np.testing.assert_allclose(gaps, np.pi / iterations, atol=1e-6)
    if iterations % 2 == 0:  # exact opposites: the slice kernel shares their slices (PAIRED)
        np.testing.assert_array_equal(d[1::2], -d[0::2])
    if iterations == 4:
        np.testing.assert_allclose(d, [[1, 0], [-1, 0], [0, 1], [0, -1]], atol=1e-6)
        assert turn == pytest.approx(np.pi / 4)


def test_accuracy_bar_on_analytic_scenes(holdout_data):
    """The bar (RMSE <= 0.05, correlation >= 0.95) with the defaults at 16 samples on the
    held-out set: met on sphere, wall and corner (box: below)."""
    from gpgpu_fx import calibrate

    e = calibrate.evaluate({}, 16, holdout_data)
    for k in ("sphere", "wall", "corner"):
        assert e[k]["rmse"] <= 0.05 and e[k]["correlation"] >= 0.95


@pytest.mark.xfail(strict=True, reason="box misses the bar (held-out, 16 samples, defaults: "
                   "0.053 / 0.896, SLICE_CALIBRATION); the screen does not hold it: ray "
                   "marching the G-buffer itself with 256 rays per pixel reaches 0.041 / 0.938 "
                   "at best, 0.040 / 0.943 with the back faces (benchmarks/ssao_ceiling.py; "
                   "test_screen_ceiling_below_the_box_bar)")
def test_accuracy_bar_on_box(holdout_data):
    from gpgpu_fx import calibrate

    e = calibrate.evaluate({}, 16, holdout_data)["box"]
    assert e["rmse"] <= 0.05 and e["correlation"] >= 0.95


def _ceiling():
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "ssao_ceiling.py"
    spec = importlib.util.spec_from_file_location("ssao_ceiling", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_screen_ceiling_below_the_box_bar(holdout_data):
    """The ceiling benchmark's screen-space ray marcher: no occlusion on a flat plane at a
    grazing and a steep tilt (no self-occlusion: the exact tangent-plane depth); on the
    box, even with the back faces (exact thickness), correlation stays under the 0.95 bar
    at 64 rays (0.937 at 256 in the benchmark): what the box hides is not on the screen."""
    mod = _ceiling()
    for tilt in (12.0, 60.0):
        sc = g.flat_plane(64, 48, tilt)
        assert mod.screen_traced_ao(sc, np.inf, rays=16, steps=8).max() == 0.0
    sc, truth = next(d for d in holdout_data if d[0].name == "box")
    ao = mod.screen_traced_ao(sc, 0.0, rays=64, steps=12, back=True)
    assert rmse(ao, truth, sc.valid) < 0.05  # it does see the visible occluders
    assert correlation(ao, truth, sc.valid) < 0.95


def _blender():
    if not BLENDER.exists():
        pytest.skip("shared Blender G-buffer not present")
    from gpgpu_fx.io import read_image

    P = np.asarray(read_image(BLENDER, "ViewLayer.Position"), np.float32)
    N = np.asarray(read_image(BLENDER, "ViewLayer.Normal"), np.float32)
    z = np.asarray(read_image(BLENDER, "ViewLayer.Depth"), np.float32)
    z = z[..., 0] if z.ndim == 3 else z
    cy = 1.0 - np.asarray(read_image(BLENDER, "ViewLayer.Ambient Occlusion"), np.float32)[..., 0]
    return P, N, z, cy


def test_blender_correlation_with_cycles_ao():
    """The bar: correlation >= 0.9 with Cycles' AO at the defaults (measured 0.934, RMSE
    0.061)."""
    P, N, z, cy = _blender()
    ao = fx.ssao(P, N, depth=z, radius=1.0)  # the JSON's ao_distance is 1.0
    m = (z > 0) & (z < 1e9)
    assert correlation(ao, cy, m) >= 0.9
    assert rmse(ao, cy, m) < 0.07


def test_blender_article_estimator():
    """The article's sum: 0.894 / RMSE 0.077 at 16 samples (under the bar), 0.908 with
    blur=1 and 0.910 with blur=2, which remove its 16-sample noise."""
    P, N, z, cy = _blender()
    m = (z > 0) & (z < 1e9)
    ao = fx.ssao(P, N, depth=z, radius=1.0, estimator="article")
    assert 0.888 < correlation(ao, cy, m) < 0.9
    assert rmse(ao, cy, m) < 0.08
    for b in (1, 2):
        ab = fx.ssao(P, N, depth=z, radius=1.0, blur=b, estimator="article")
        assert correlation(ab, cy, m) >= 0.9


# -- helpers ------------------------------------------------------------------------------
@pytest.mark.parametrize("radial", [False, True])
def test_position_from_depth_round_trip(radial, scenes):
    sc = scenes["sphere"]
    depth = np.linalg.norm(sc.position, axis=-1) if radial else sc.position[..., 2]
    p = fx.position_from_depth(depth.astype(np.float32), fov_y=sc.fov_y, radial=radial)
    np.testing.assert_allclose(p, sc.position, rtol=2e-5, atol=2e-5)
    pn = fx.position_from_depth((-depth).astype(np.float32), fov_y=sc.fov_y, radial=radial, convention="-z")
    np.testing.assert_allclose(pn, p, rtol=1e-6, atol=1e-6)


def test_normals_from_position(scenes):
    sc = scenes["box"]
    n = fx.normals_from_position(sc.position)
    ok = sc.valid & (np.einsum("hwc,hwc->hw", n, sc.normal) > 0)
    assert ok.mean() > 0.95 * sc.valid.mean()
    assert np.median(np.einsum("hwc,hwc->hw", n, sc.normal)[sc.valid]) > 0.9999
    assert (n[~sc.valid] == 0).all()


def test_composite_ao():
    rng = np.random.default_rng(0)
    col = rng.random((8, 9, 4)).astype(np.float32)
    ao = rng.random((8, 9)).astype(np.float32)
    out = fx.composite_ao(col, ao)
    np.testing.assert_allclose(out[..., :3], col[..., :3] * (1 - ao[..., None]), rtol=1e-6)
    np.testing.assert_array_equal(out[..., 3], col[..., 3])


def test_quality_auto_meets_budget(scenes):
    sc = scenes["sphere"]
    pick = fx.auto_quality(sc.position, sc.normal, radius=1.0, error_budget=0.03)
    assert pick["estimated_rmse"] <= 0.03
    tight = fx.auto_quality(sc.position, sc.normal, radius=1.0, error_budget=0.005)
    assert fx._setting_cost(tight) >= fx._setting_cost(pick)
    ao = fx.ssao(sc.position, sc.normal, radius=1.0, quality="auto", error_budget=0.03)
    assert ao.shape == (H, W) and np.isfinite(ao).all()
    # the estimate is honest: the picked setting's error against a 32-sample run on the
    # full frame is near the estimate made on the small copy
    p = pick
    full = fx.ssao(sc.position, sc.normal, radius=1.0, samples=p["samples"], half_res=p["half_res"],
                   blur=p["blur"])
    ref32 = fx.ssao(sc.position, sc.normal, radius=1.0, samples=32)
    assert rmse(full, ref32, sc.valid) <= 0.03 + 0.01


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


def test_bad_parameters_are_usage_errors(scenes):
    from gpgpu_fx.errors import UsageError

    sc = scenes["sphere"]
    for kw in (dict(samples=6), dict(samples=36), dict(radius=0.0), dict(blur=-1), dict(quality="best"),
               dict(cutoff=-1.0), dict(falloff=1.5), dict(pattern="disk"), dict(contrast=2.0),
               dict(radius_power=9.0), dict(radius_mult=0.0), dict(estimator="gtao")):
        with pytest.raises(UsageError):
            fx.ssao(sc.position, sc.normal, **kw)


def test_registered_for_pipelines():
    from gpgpu_fx.registry import get

    s = get("ssao")
    assert s.inputs == ("position", "normal") and s.optional_inputs == ("depth", "back_position")
    assert get("composite_ao").inputs == ("color", "ao")
    assert get("position_from_depth").inputs == ("depth",)


def test_cli_blender_add_channel(tmp_path):
    if not BLENDER.exists():
        pytest.skip("shared Blender G-buffer not present")
    from gpgpu_fx.cli.main import main
    from gpgpu_fx.io import image_info, read_image

    out = tmp_path / "copy.exr"
    assert main(["ssao", str(BLENDER), "-o", str(out), "--add-channel"]) == 0
    src, dst = image_info(BLENDER), image_info(out)
    assert [p.channels for p in dst.parts[:-1]] == [p.channels for p in src.parts]
    assert dst.parts[-1].channels == ["ViewLayer.SSAO.Y"]
    ao = np.asarray(read_image(out, "ViewLayer.SSAO.Y"))
    assert np.isfinite(ao).all() and 0 <= ao.min() and ao.max() <= 1
    assert main(["ssao", str(tmp_path / "missing.exr"), "-o", str(tmp_path / "x.exr")]) == 1


@pytest.mark.parametrize("names", [("P", "N", None), ("position", "normal", None), ("P", "N", "Z")])
def test_cli_detects_channel_names(names, tmp_path, scenes):
    from gpgpu_fx.cli.main import main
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
    assert main(["ssao", str(src), "-o", str(out)]) == 0
    got = np.asarray(read_image(out))
    got = got[..., 0] if got.ndim == 3 else got
    want = fx.ssao(pos, sc.normal, radius=1.0)
    assert np.abs(got - want).max() < 2e-3
    assert main(["ssao", str(src), "-o", str(out), "--estimator", "slice"]) == 0
    got = np.asarray(read_image(out))
    got = got[..., 0] if got.ndim == 3 else got
    assert np.abs(got - fx.ssao(pos, sc.normal, radius=1.0, estimator="slice")).max() < 2e-3
    # flags override detection: a wrong layer name is a one-line channel error (exit 1)
    assert main(["ssao", str(src), "-o", str(out), "--position", "nosuch"]) == 1
