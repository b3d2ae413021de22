"""The gpgpu-fx command: subcommands, outputs, one-line errors and exit codes."""

from __future__ import annotations

import numpy as np

import gpgpu_fx
from gpgpu_fx.reference.grayscale import grayscale as ref_grayscale

from .conftest import run_cli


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
