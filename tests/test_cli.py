"""The gpgpu-fx command: subcommands, outputs, one-line errors and exit codes."""

from __future__ import annotations

import numpy as np

import gpgpu_fx
from gpgpu_fx.reference.grayscale import grayscale as ref_grayscale

from .conftest import ROOT, run_cli


def _one_line_error(proc, code=1):
    assert proc.returncode == code, proc.stderr
    lines = [l for l in proc.stderr.splitlines() if l.strip()]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


def test_help_lists_subcommands():
    proc = run_cli("--help")
    assert proc.returncode == 0
    for cmd in ("devices", "info", "grayscale", "bench"):
        assert cmd in proc.stdout


def test_devices_lists_pocl():
    proc = run_cli("devices")
    assert proc.returncode == 0
    default = [ln for ln in proc.stdout.splitlines() if ln.startswith("* ")]
    # piped: the default device on one whole line, its name not cut to fit a terminal
    assert len(default) == 1 and "Portable Computing Language / " in default[0], proc.stdout
    assert "…" not in proc.stdout


def test_grayscale_png(tmp_path):
    rng = np.random.default_rng(2)
    img = rng.integers(0, 256, (40, 64, 4), dtype=np.uint8)
    gpgpu_fx.write_image(tmp_path / "in.png", img)
    proc = run_cli("grayscale", str(tmp_path / "in.png"), "-o", str(tmp_path / "out.png"),
                   "--method", "rec601")
    assert proc.returncode == 0, proc.stderr
    out = gpgpu_fx.read_image(tmp_path / "out.png")
    assert out.shape == (40, 64)
    assert np.abs(out.astype(int) - ref_grayscale(img, "rec601").astype(int)).max() <= 1


def test_grayscale_exr_keeps_windows(exr_images, tmp_path):
    src = exr_images / "DisplayWindow/t03.exr"
    proc = run_cli("grayscale", str(src), "-o", str(tmp_path / "g.exr"))
    assert proc.returncode == 0, proc.stderr
    info = gpgpu_fx.image_info(tmp_path / "g.exr").parts[0]
    assert info.display_window == (30, 20, 370, 280) and info.channels == ["Y"]


def test_info_prints_parts_and_windows(exr_images):
    proc = run_cli("info", str(exr_images / "Beachball/multipart.0001.exr"))
    assert proc.returncode == 0
    assert "10 part(s)" in proc.stdout and "depth_left" in proc.stdout
    assert "(688, 245) 877x876" in proc.stdout and "2048x1556" in proc.stdout and "half" in proc.stdout


def test_damaged_files_one_line_errors(exr_images):
    files = sorted(p for p in (exr_images / "Damaged").iterdir() if p.suffix != ".rst")
    for f in files:
        line = _one_line_error(run_cli("grayscale", str(f), "-o", "/tmp/never.png"))
        assert f.name in line and "cannot read" in line


def test_missing_file_and_unknown_channel(tmp_path, blender_gbuffer):
    line = _one_line_error(run_cli("grayscale", str(tmp_path / "none.png"), "-o", str(tmp_path / "o.png")))
    assert "no such file" in line
    line = _one_line_error(run_cli("grayscale", str(blender_gbuffer), "--channels", "P.X,P.Y,P.Z",
                                   "-o", str(tmp_path / "o.png")))
    assert "ViewLayer.Combined.R" in line  # lists what the file has
    assert not (tmp_path / "o.png").exists()


def test_usage_errors_exit_2(tmp_path):
    proc = run_cli("grayscale", "x.png", "-o", "y.png", "--method", "bogus")
    assert proc.returncode == 2
    line = _one_line_error(run_cli("bench"), code=2)
    assert "--all" in line


def test_bad_device_spec(tmp_path):
    line = _one_line_error(run_cli("--device", "no-such-gpu", "grayscale", "a.png", "-o", "b.png"))
    assert "no OpenCL device matches" in line


def test_no_device_says_how_to_get_one(monkeypatch, capsys, tmp_path):
    from gpgpu_fx import runtime
    from gpgpu_fx.cli.main import main

    gpgpu_fx.write_image(tmp_path / "in.png", np.zeros((4, 4, 3), np.uint8))
    monkeypatch.setattr(runtime, "_all_devices", lambda: [])
    monkeypatch.setattr(runtime, "_default", None)
    code = main(["grayscale", str(tmp_path / "in.png"), "-o", str(tmp_path / "out.png")])
    err = capsys.readouterr().err
    assert code == 1 and "pocl-binary-distribution" in err and len(err.strip().splitlines()) == 1


def test_bench_json_and_chart(tmp_path):
    import json

    proc = run_cli("bench", "grayscale", "--size", "256x128", "--repeat", "2",
                   "--json", str(tmp_path / "b.json"), "--chart", str(tmp_path / "b.png"))
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "b.json").read_text())
    settings = {r["setting"] for r in data["rows"]}
    assert {"seed u8", "rec709 u8", "rec601 u8", "numpy reference rec601"} <= settings
    for r in data["rows"]:
        if not r["baseline"]:
            assert r["device_ms"] > 0 and r["error"] <= 1.0
    assert (tmp_path / "b.png").stat().st_size > 1000
    # piped (not a terminal): one complete line per setting, with every figure the JSON has
    lines = proc.stdout.splitlines()
    for r in data["rows"]:
        row = [ln for ln in lines if ln.startswith(f"  {r['setting']}")]
        assert len(row) == 1, f"{r['setting']!r} not on one line in:\n{proc.stdout}"
        if r["device_ms"] is not None:
            assert "device " in row[0] and " ms" in row[0]
        for key in r.get("extra", {}):
            assert f"{key}=" in row[0]
    assert not any(ch in proc.stdout for ch in "│┃━─…")  # no table drawing, nothing cut


# -- #18: what used to be an untyped exception or a silent wrong result --------------------

def test_bad_values_are_usage_errors_exit_2(tmp_path, blender_gbuffer):
    """Each case of the careless-user report: one line, exit 2, never an untyped error."""
    house = str(ROOT / "samples" / "house.png")
    pipe = str(ROOT / "samples" / "pipelines" / "grayscale_mlaa.toml")
    (tmp_path / "bin.toml").write_bytes(bytes(range(256)))
    (tmp_path / "n5.toml").write_text("nodes = 5\n")
    (tmp_path / "tpl.toml").write_text('[inputs.a]\n[[outputs]]\nsource = "a"\nfile = "{out.__class__.__mro__}.png"\n')
    (tmp_path / "empty.npy").write_bytes(b"")
    (tmp_path / "h1.ply").write_text("ply\nformat ascii 1.0\nelement vertex x\nend_header\n")
    (tmp_path / "h5.ply").write_text("ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\n"
                                     "property float y\nproperty float z\nend_header\n1 2 3\n")
    out = str(tmp_path / "o.png")
    cases = [
        ("ssao", str(blender_gbuffer), "-o", str(tmp_path / "a.exr"), "--seed", "-1"),
        ("ssao", str(blender_gbuffer), "-o", str(tmp_path / "a.exr"), "--error-budget", "-1", "--quality", "auto"),
        ("ssao", str(blender_gbuffer), "-o", str(tmp_path / "a.exr"), "--error-budget", "nan", "--quality", "auto"),
        ("ssao", str(blender_gbuffer), "-o", str(tmp_path / "a.exr"), "--depth", "ViewLayer.Position"),
        ("mlaa", house, "-o", out, "--max-search", "99999999999"),
        ("run", pipe, house, "-o", out, "--set", "aa.max_search=1e20"),
        ("noise", "--dynamic", "-o", str(tmp_path / "n.#.png"), "--frames", ""),
        ("noise", "--dynamic", "-o", str(tmp_path / "n.#.png"), "--frames", "1.5-3"),
        ("batch", pipe, str(tmp_path / "x.#.png"), "-o", str(tmp_path / "y.#.png"), "--frames", "1", "--workers", "0"),
        ("run", str(tmp_path / "bin.toml"), house, "-o", out),
        ("run", str(tmp_path / "n5.toml"), house, "-o", out),
        ("run", str(tmp_path / "tpl.toml"), house, "-o", out),
        ("bounds", str(tmp_path / "empty.npy")),
        ("bounds", str(tmp_path / "h1.ply")),
        ("bounds", str(tmp_path / "h5.ply")),
    ]
    for args in cases:
        line = _one_line_error(run_cli(*args), code=2)
        assert "GPGPU_FX_DEBUG" not in line, (args, line)
    assert not list(tmp_path.glob("*.png")) and not list(tmp_path.glob("*__class__*"))


def test_mlaa_depth_threshold_reaches_the_effect(tmp_path):
    yy, xx = np.mgrid[0:40, 0:48]
    inside = (yy - 20) ** 2 + (xx - 24) ** 2 < 12 ** 2  # a disc at depth 1 before a wall at 1.6
    z = np.where(inside, 1.0, 1.6).astype(np.float32)
    rgb = np.repeat(np.where(inside, 0.9, 0.1)[..., None], 3, 2).astype(np.float32)
    gpgpu_fx.write_image(tmp_path / "z.exr", np.concatenate([rgb, z[..., None]], 2), channels=["R", "G", "B", "Z"])
    outs = []
    for t in ("0.1", "0.9"):
        o = tmp_path / f"aa{t}.exr"
        r = run_cli("mlaa", str(tmp_path / "z.exr"), "-o", str(o), "--edges", "depth", "--channels", "R,G,B",
                    "--depth-threshold", t)
        assert r.returncode == 0, r.stderr
        outs.append(np.asarray(gpgpu_fx.read_image(o)))
    want = [gpgpu_fx.mlaa(rgb, edges="depth", depth=z, depth_threshold=t) for t in (0.1, 0.9)]
    assert not np.array_equal(outs[0], outs[1])
    for got, w in zip(outs, want):
        np.testing.assert_array_equal(got, w)
    _one_line_error(run_cli("mlaa", str(tmp_path / "z.exr"), "-o", str(tmp_path / "x.exr"), "--edges", "depth",
                            "--channels", "R,G,B", "--depth-threshold", "-5"), code=2)
