"""Pipeline graph, validation and schedule: only the needed nodes run and only the needed
channels are read, buffers are freed after their last consumer and reused, results equal
the effects called directly, ``--set`` and the ``run`` command."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gpgpu_fx import Pipeline, composite_ao, grayscale, mlaa, read_image, ssao
from gpgpu_fx import io as gio
from gpgpu_fx import registry
from gpgpu_fx.errors import ChannelError, UsageError
from gpgpu_fx.image import DeviceImage
from gpgpu_fx.pipeline.testdata import CHANNELS, FOV_Y, gbuffer, write_frames
from gpgpu_fx.runtime import get_device
from tests.conftest import ROOT, run_cli

SAMPLES = ROOT / "samples" / "pipelines"


def chain(n: int, pointwise_tail: bool = True) -> Pipeline:
    """beauty -> g1 -> ... -> gn (grayscale keeping channels: same-size float buffers)."""
    p = Pipeline("chain")
    p.input("beauty", channels="R,G,B,A")
    prev = "beauty"
    for i in range(1, n + 1):
        p.node(f"g{i}", "grayscale", image=prev, keep_channels=True, method="rec709")
        prev = f"g{i}"
    p.output(prev)
    return p


@pytest.fixture(scope="module")
def rgba() -> np.ndarray:
    rng = np.random.default_rng(3)
    return rng.random((48, 64, 4), dtype=np.float32)


@pytest.fixture(scope="module")
def gframe(tmp_path_factory) -> Path:
    return write_frames(tmp_path_factory.mktemp("g") / "g.{}.exr", [1], 90, 160)[0]


# -- validation ------------------------------------------------------------------------

def _err(fn, cls=UsageError) -> str:
    with pytest.raises(cls) as ei:
        fn()
    msg = str(ei.value)
    assert "\n" not in msg
    return msg


def test_unknown_effect():
    p = Pipeline.from_dict({"inputs": {"a": {}}, "nodes": {"x": {"effect": "blurr", "inputs": {"image": "a"}}},
                            "outputs": [{"source": "x"}]})
    assert "unknown effect 'blurr'" in _err(p.validate)


def test_unknown_parameter_and_wrong_type():
    p = chain(1)
    p.nodes["g1"].params["strength"] = 2
    assert "no parameter 'strength'" in _err(p.validate)
    p = chain(1)
    p.nodes["g1"].params["method"] = "rec2020"
    assert "one of 'seed', 'rec709', 'rec601'" in _err(p.validate)
    p = chain(1)
    p.nodes["g1"].params["keep_channels"] = 1
    assert "takes bool" in _err(p.validate)
    p = Pipeline()
    p.input("a")
    p.node("aa", "mlaa", image="a", threshold="high")
    p.output("aa")
    assert "'threshold' of 'mlaa' takes float" in _err(p.validate)
    p.nodes["aa"].params["threshold"] = 8  # an int where a float is expected is converted
    p.validate()
    assert p.nodes["aa"].params["threshold"] == 8.0 and isinstance(p.nodes["aa"].params["threshold"], float)


def _graph(nodes: dict[str, tuple[str, dict]], out: str | None) -> Pipeline:
    p = Pipeline()
    p.input("a")
    for name, (effect, kw) in nodes.items():
        p.node(name, effect, **kw)
    if out:
        p.output(out)
    return p


def test_missing_input_unknown_source_cycle():
    assert "missing input 'normal'" in _err(_graph({"ao": ("ssao", {"position": "a"})}, "ao").validate)
    assert "unknown source 'nope'" in _err(_graph({"x": ("mlaa", {"image": "nope"})}, "x").validate)
    cyc = _graph({"x": ("grayscale", {"image": "y"}), "y": ("grayscale", {"image": "x"})}, "y")
    assert "cycle y -> x -> y" in _err(cyc.validate) or "cycle x -> y -> x" in _err(cyc.validate)
    p = Pipeline()
    p.input("a")
    p.node("x", "grayscale", image="a")
    assert "no outputs" in _err(p.validate)
    with pytest.raises(UsageError, match="two nodes"):
        p.node("x", "grayscale", image="a")


def test_toml_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[nodes.x\neffect = 1")
    assert "not valid TOML" in _err(lambda: Pipeline.from_toml(bad))
    bad.write_text('[nodes.x]\neffect = "mlaa"\ncolour = 1\n')
    assert "unknown key(s) colour" in _err(lambda: Pipeline.from_toml(bad))
    assert "cannot read pipeline" in _err(lambda: Pipeline.from_toml(tmp_path / "none.toml"))


def test_channel_not_in_file(gframe):
    p = Pipeline.from_toml(SAMPLES / "ssao_composite_mlaa.toml")
    p.inputs["normal"].channels = "ViewLayer.Normals"
    msg = _err(lambda: p.check_files([str(gframe)]), ChannelError)
    assert "input 'normal'" in msg and "ViewLayer.Normal.X" in msg  # lists what the file has
    r = run_cli("run", str(SAMPLES / "ssao_composite_mlaa.toml"), str(gframe), "-o",
                str(gframe.parent / "o.exr"), "--set", "normal.channels=N")
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1 and "has no channel(s) N" in r.stderr


# -- schedule --------------------------------------------------------------------------

def test_only_needed_nodes_run(monkeypatch, rgba):
    calls = []
    real = registry.get("grayscale")

    def counted(image, method="seed", keep_channels=False, device=None):
        calls.append(method)
        return real.func(image, method, keep_channels, device)

    spec = registry.EffectSpec("counted", counted, ("image",), ("image",), dict(real.params), pointwise=True)
    monkeypatch.setitem(registry._REGISTRY, "counted", spec)
    p = Pipeline()
    p.input("beauty")
    p.node("used", "counted", image="beauty", method="rec601", keep_channels=True)
    p.node("unused", "counted", image="beauty", method="seed")
    p.node("after_unused", "counted", image="unused", method="rec709")
    p.output("used")
    p.output("after_unused")
    res = p.run({"beauty": rgba}, outputs=["used"])
    assert calls == ["rec601"]
    np.testing.assert_array_equal(res.outputs["used"], grayscale(rgba, "rec601", keep_channels=True))
    assert [n.name for n in res.stats.nodes] == ["used"]
    assert "not needed: unused, after_unused" in p.plan(["used"]).explain()
    calls.clear()
    p.run({"beauty": rgba})
    assert sorted(calls) == ["rec601", "rec709", "seed"]


def test_only_needed_channels_read(monkeypatch, gframe):
    seen = []
    real = gio.read_image

    def spy(path, channels=None, part=None, dtype=None):
        seen.append(channels)
        return real(path, channels, part, dtype)

    monkeypatch.setattr(gio, "read_image", spy)
    p = Pipeline.from_toml(SAMPLES / "ssao_composite_mlaa.toml")
    res = p.run_files([gframe], gframe.parent / "ao_only.exr", outputs=["ao"])
    assert sorted(seen) == ["ViewLayer.Depth.Z", "ViewLayer.Normal", "ViewLayer.Position"]  # no beauty
    h, w = 90, 160
    assert res.stats.bytes_read == h * w * 4 * 7  # 3 + 3 + 1 float channels, nothing else
    assert [n.name for n in res.stats.nodes] == ["ao"]
    assert res.stats.bytes_down == h * w * 4  # only the requested AO comes back
    assert read_image(gframe.parent / "ao_only.exr").meta.channels == ["AO"]


def test_input_passthrough_stays_on_host(rgba):
    p = Pipeline()
    p.input("beauty")
    p.node("g", "grayscale", image="beauty")
    p.output("beauty", name="copy")
    p.output("g")
    res = p.run({"beauty": rgba}, outputs=["copy"])
    assert res.stats.bytes_up == 0 and res.stats.nodes == []
    np.testing.assert_array_equal(res.outputs["copy"], rgba)


def test_buffers_freed_and_reused(rgba):
    dev = get_device()
    n = 6
    nb = rgba.nbytes
    p = chain(n)
    p.run({"beauty": rgba})  # warm: programs built, pool holds the buffers
    before = dev.pool.allocations
    res = p.run({"beauty": rgba})
    # each step needs only its input and its output alive
    assert res.stats.peak_bytes == 2 * nb
    assert dev.pool.allocations == before  # the second run allocated nothing new
    kept = p.run({"beauty": rgba}, free=False)
    assert kept.stats.peak_bytes == (n + 1) * nb
    np.testing.assert_array_equal(kept.outputs[f"g{n}"], res.outputs[f"g{n}"])


def test_one_value_two_outputs_freed(rgba):
    dev = get_device()
    p = chain(2)
    p.output("g2", name="again", file="{dir}/again{ext}")
    p.run({"beauty": rgba})
    base = dev.pool.in_use
    res = p.run({"beauty": rgba})
    np.testing.assert_array_equal(res.outputs["g2"], res.outputs["again"])
    del res
    assert dev.pool.in_use == base  # nothing left out of the pool once the results are dropped


def test_fusable_chains_found():
    p = chain(3)
    p.node("aa", "mlaa", image="g3")
    p.node("g4", "grayscale", image="aa", keep_channels=True)
    p.outputs = []
    p.output("g4")
    p.output("g2")  # a requested intermediate breaks the chain
    assert p.plan().groups == [["g1", "g2"]]


def test_device_images_in_and_not_released(rgba):
    dev = get_device()
    d = DeviceImage.from_numpy(rgba, dev, zero_copy=False)
    res = chain(2).run({"beauty": d})
    np.testing.assert_array_equal(d.to_numpy(), rgba)  # the caller's buffer is intact
    want = grayscale(grayscale(rgba, "rec709", keep_channels=True), "rec709", keep_channels=True)
    np.testing.assert_array_equal(res.outputs["g2"], want)


@pytest.mark.parametrize("as_device", [False, True])
def test_half_in_half_out_in_memory(rgba, as_device):
    """Half inputs give half outputs, numpy or DeviceImage in: the float32 values of the
    same values' run rounded to half (intermediates stay float32); float32 stays float32."""
    half = rgba.astype(np.float16)
    ao = half[..., 0].copy()
    p = Pipeline()
    p.input("image")
    p.input("ao")
    p.node("lit", "composite_ao", color="image", ao="ao")
    p.node("aa", "mlaa", image="lit", threshold=8)
    p.output("lit")
    p.output("aa")
    up = (lambda a: DeviceImage.from_numpy(a, get_device(), zero_copy=False)) if as_device else (lambda a: a)
    got = p.run({"image": up(half), "ao": up(ao)}).outputs
    want = p.run({"image": half.astype(np.float32), "ao": ao.astype(np.float32)}).outputs
    lit32 = composite_ao(half.astype(np.float32), ao.astype(np.float32))
    np.testing.assert_array_equal(want["aa"], mlaa(lit32, threshold=8))
    for k in ("lit", "aa"):
        assert want[k].dtype == np.float32 and got[k].dtype == np.float16, k
        np.testing.assert_array_equal(got[k], want[k].astype(np.float16))


def test_python_call_form(rgba):
    p = Pipeline()
    p.input("image")
    p.node("aa", "mlaa", image="image", threshold=8)
    p.output("aa")
    np.testing.assert_array_equal(p(image=rgba)["aa"], mlaa(rgba, threshold=8))


# -- results equal the effects called directly ----------------------------------------

def _direct_ssao_chain(beauty, pos, nrm, depth, **ao_kw):
    ao = ssao(pos, nrm, depth=depth, **ao_kw)
    return mlaa(composite_ao(beauty, ao)), ao


def test_sample_ssao_pipeline_synthetic(gframe, tmp_path):
    out = tmp_path / "o.exr"
    Pipeline.from_toml(SAMPLES / "ssao_composite_mlaa.toml").run_files([gframe], out)
    g = gbuffer(90, 160, 1)
    aa, ao = _direct_ssao_chain(g[..., 0:4], g[..., 4:7], g[..., 7:10], g[..., 10], samples=16,
                                radius=1.0, fov_y=FOV_Y, blur=2)
    img = read_image(out)
    assert img.meta.channels == ["R", "G", "B", "A", "AO"]
    np.testing.assert_array_equal(img[..., :4], aa)
    np.testing.assert_array_equal(img[..., 4], ao)
    # nothing occludes the wall far from the sphere (near it: tests/test_ssao.py,
    # test_sphere_just_before_a_wall_occludes_it, a known failure)
    from scipy.ndimage import distance_transform_edt

    dist = distance_transform_edt(g[..., 6] > 7.2)
    assert ao[dist >= 40].min() > 1 - 1e-6


def test_sample_ssao_pipeline_blender(blender_gbuffer, tmp_path):
    out = tmp_path / "o.exr"
    res = Pipeline.from_toml(SAMPLES / "ssao_composite_mlaa.toml").run_files([blender_gbuffer], out)
    rd = {k: read_image(blender_gbuffer, f"ViewLayer.{k}") for k in ("Combined", "Position", "Normal", "Depth")}
    aa, ao = _direct_ssao_chain(rd["Combined"], rd["Position"], rd["Normal"], rd["Depth"],
                                samples=16, radius=1.0, fov_y=22.9, blur=2)
    img = read_image(out)
    np.testing.assert_array_equal(img[..., :4], aa)
    np.testing.assert_array_equal(img[..., 4], ao)
    # Cycles' AO pass (1 = open) as a sanity bound: SSAO darkens where it is occluded
    ref = read_image(blender_gbuffer, "ViewLayer.Ambient Occlusion")[..., 0]
    assert np.corrcoef(ref.ravel(), ao.ravel())[0, 1] > 0.3
    z = np.asarray(rd["Depth"])
    fg = np.isfinite(z) & (z > 0)
    # the bar (>= 0.9 against Cycles) holds for the sample pipeline's settings
    assert np.corrcoef(ref[fg], ao[fg])[0, 1] >= 0.9
    assert res.stats.peak_bytes > 0 and [n.name for n in res.stats.nodes] == ["ao", "lit", "aa"]


def test_sample_grayscale_mlaa_and_set(tmp_path):
    src = ROOT / "samples" / "house.png"
    out = tmp_path / "g.png"
    r = run_cli("run", str(SAMPLES / "grayscale_mlaa.toml"), str(src), "-o", str(out),
                "--set", "aa.threshold=8", "--set", "gray.method=rec601", "--stats")
    assert r.returncode == 0, r.stderr
    assert "peak device memory" in r.stdout and "device ms" in r.stdout and "host->device" in r.stdout
    img = read_image(src, "R,G,B")
    want = mlaa(grayscale(np.asarray(img), "rec601"), threshold=8)
    np.testing.assert_array_equal(np.asarray(read_image(out)), want)
    for bad, text in [("aa.threshold=abc", "takes float"), ("aa.nope=1", "no parameter 'nope'"),
                      ("zz.threshold=1", "no node 'zz'"), ("threshold=1", "NODE.PARAM=VALUE")]:
        r = run_cli("run", str(SAMPLES / "grayscale_mlaa.toml"), str(src), "-o", str(out), "--set", bad)
        assert r.returncode == 2 and text in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_separate_output_files(gframe, tmp_path):
    p = Pipeline.from_toml(SAMPLES / "ssao_composite_mlaa.toml")
    p.outputs[1].file = "{dir}/ao/{stem}_ao{ext}"
    p.outputs[1].dtype = "half"
    p.run_files([gframe], tmp_path / "beauty.exr")
    assert read_image(tmp_path / "beauty.exr").meta.channels == ["R", "G", "B", "A"]
    ao = read_image(tmp_path / "ao" / "beauty_ao.exr")
    assert ao.meta.channels == ["AO"] and ao.dtype == np.float16


def test_beachball_depth_only(exr_images, tmp_path):
    src = exr_images / "Beachball" / "multipart.0001.exr"
    if not src.is_file():
        pytest.skip("Beachball sequence not present")
    from gpgpu_fx import normals_from_position, position_from_depth

    out = tmp_path / "bb.exr"
    Pipeline.from_toml(SAMPLES / "beachball_depth_ssao.toml").run_files([src], out)
    z = read_image(src, "Z", part="depth_left", dtype=np.float32)
    beauty = read_image(src, part="rgba_left", dtype=np.float32)
    pos = position_from_depth(z, fov_y=40.0)
    ao = ssao(pos, normals_from_position(pos), samples=16, radius=0.5, fov_y=40.0)
    img = read_image(out)
    assert img.meta.channels == ["R", "G", "B", "A", "AO"]
    assert img.meta.data_window == beauty.meta.data_window  # the part's window is kept
    # half parts in, half out: the nodes compute in float32 (the half values widen exactly)
    # and only the written file is rounded to half
    assert img.dtype == np.float16
    np.testing.assert_array_equal(img[..., 4], ao.astype(np.float16))
    np.testing.assert_array_equal(img[..., :4], mlaa(composite_ao(beauty, ao)).astype(np.float16))


def test_channels_named_in_file(gframe, tmp_path):
    p = Pipeline()
    p.input("beauty", channels="ViewLayer.Combined")
    p.node("g", "grayscale", image="beauty", keep_channels=True)
    p.output("g")
    p.run_files([gframe], tmp_path / "g.exr")
    assert read_image(tmp_path / "g.exr").meta.channels == CHANNELS[:4]  # carried from the input


def test_inputs_from_two_files_and_only(tmp_path):
    """file = 1 reads the second IN; --only writes one output and runs only its nodes."""
    a, b = write_frames(tmp_path / "f.{}.exr", [1, 2], 60, 96)
    pipe = tmp_path / "two.toml"
    pipe.write_text("""
[inputs.color]
channels = "ViewLayer.Combined"
[inputs.occ]
channels = "ViewLayer.Depth.Z"
file = 1
[nodes.lit]
effect = "composite_ao"
inputs = { color = "color", ao = "occ" }
[nodes.gray]
effect = "grayscale"
inputs = { image = "color" }
[[outputs]]
source = "lit"
[[outputs]]
source = "gray"
file = "{dir}/gray{ext}"
""")
    out = tmp_path / "o.exr"
    r = run_cli("run", str(pipe), str(a), str(b), "-o", str(out), "--only", "lit", "--explain")
    assert r.returncode == 0, r.stderr
    assert "run lit" in r.stdout and "not needed: gray" in r.stdout
    assert not (tmp_path / "gray.exr").exists()
    ga, gb = gbuffer(60, 96, 1), gbuffer(60, 96, 2)
    want = composite_ao(ga[..., :4], np.ascontiguousarray(gb[..., 10]))
    np.testing.assert_array_equal(np.asarray(read_image(out)), want)
    r = run_cli("run", str(pipe), str(a), "-o", str(out))
    assert r.returncode == 2 and "input 'occ' reads file 1 but 1 input file(s) were given" in r.stderr


def test_generator_output_stays_on_device():
    from gpgpu_fx import cellular

    p = Pipeline("tex")
    p.node("tex", "cellular", shape=[64, 96], cells=4, feature="f2-f1")
    p.node("aa", "mlaa", image="tex")
    p.output("aa")
    res = p.run({})
    assert res.stats.host_round_trips == []  # the generator's result was not downloaded
    np.testing.assert_array_equal(res.outputs["aa"], mlaa(cellular((64, 96), 4, "f2-f1")))
