"""Every command and library example in the README runs, so the README cannot rot.

Shell blocks (```bash) run line by line, with the installed ``gpgpu-fx`` command, in a
scratch folder that holds a copy of the clone's ``samples/`` (what a user who cloned the
repository has beside them); ``pip install`` lines are skipped (the suite runs in the
installed environment) and so is the test command itself. ``gpgpu-fx bench`` lines run with
``--quick`` appended to keep the suite fast (the command line is checked, not the figures),
and ``gpgpu-fx demo`` with ``--no-bench`` (its benchmarks are the README's ``bench --all``
line, and CI runs the whole demo before the suite).
Python blocks run in the same folder after the shell blocks of the same section.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys

import pytest

from tests.conftest import ROOT, cli_argv, cli_env

README = ROOT / "README.md"
BLOCK = re.compile(r"```(bash|python)\n(.*?)```", re.S)


def _blocks():
    return [(m.group(1), m.group(2)) for m in BLOCK.finditer(README.read_text())]


def _commands(text: str) -> list[str]:
    cmds = []
    for line in text.splitlines():
        line = line.split(" #")[0].strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("pip ") or "pytest" in line:
            continue
        cmds.append(line)
    return cmds


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    d = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "samples", d / "samples")
    return d


def test_readme_has_runnable_blocks():
    kinds = [k for k, _ in _blocks()]
    assert "bash" in kinds and "python" in kinds


def test_readme_examples_run(scratch):
    env = cli_env()
    env.setdefault("COLUMNS", "160")
    gfx = cli_argv()
    for kind, text in _blocks():
        if kind == "python":
            proc = subprocess.run([sys.executable, "-c", text], cwd=scratch, env=env,
                                  capture_output=True, text=True, timeout=600)
            assert proc.returncode == 0, f"README python block failed:\n{text}\n{proc.stderr}"
            continue
        for cmd in _commands(text):
            argv = shlex.split(cmd)
            assert argv[0] == "gpgpu-fx", f"README shell line is not a gpgpu-fx command: {cmd}"
            if argv[1] == "bench" and "--quick" not in argv:
                argv.append("--quick")
            if argv[1] == "demo" and "--no-bench" not in argv:
                # its benchmarks are `bench --all` below (and CI runs the whole demo)
                argv.append("--no-bench")
            proc = subprocess.run(gfx + argv[1:], cwd=scratch, env=env, capture_output=True,
                                  text=True, timeout=600)
            assert proc.returncode == 0, f"README command failed: {cmd}\n{proc.stderr}"
