"""House rules a change must keep: references independent of what they check, no import
circles, one source for every constant Python and OpenCL share, no measured figures in
comments (they live in the benchmark output, docs/bench.json and the README)."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

import gpgpu_fx
from gpgpu_fx import runtime

PKG = Path(gpgpu_fx.__file__).resolve().parent
REFERENCES = sorted(p.stem for p in (PKG / "reference").glob("*.py") if p.stem != "__init__")


def _modules() -> dict[str, Path]:
    """Every module of the installed package (the CLI included) by dotted name."""
    import gpgpu_fx.cli

    out = {}
    for root, prefix in ((PKG, "gpgpu_fx"), (Path(gpgpu_fx.cli.__file__).resolve().parent, "gpgpu_fx.cli")):
        for p in root.rglob("*.py"):
            rel = p.relative_to(root).with_suffix("").parts
            if prefix == "gpgpu_fx" and rel[0] == "cli":
                continue
            name = ".".join((prefix, *rel))
            out[name[: -len(".__init__")] if name.endswith(".__init__") else name] = p
    return out


@pytest.mark.parametrize("name", REFERENCES)
def test_reference_is_plain_numpy(name):
    """Importing and using a numpy reference loads no effect and no OpenCL."""
    code = (f"import sys, gpgpu_fx.reference.{name}; "
            "bad = sorted(m for m in sys.modules if m == 'pyopencl' or m.startswith('gpgpu_fx.effects')"
            " or m == 'gpgpu_fx.runtime'); print(bad)")
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", f"gpgpu_fx.reference.{name} pulls in {out.stdout.strip()}"


def _import_time_edges(name: str, path: Path, known: set[str]) -> set[str]:
    """Package modules ``name`` imports when it is imported (module level, not under
    TYPE_CHECKING, not inside functions)."""
    tree = ast.parse(path.read_text())
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()

    def visit(nodes):
        for n in nodes:
            if isinstance(n, ast.If) and "TYPE_CHECKING" in ast.unparse(n.test):
                continue
            if isinstance(n, (ast.If, ast.Try, ast.With)):
                visit(n.body)
                visit(getattr(n, "orelse", []))
                for h in getattr(n, "handlers", []):
                    visit(h.body)
                visit(getattr(n, "finalbody", []))
            elif isinstance(n, ast.Import):
                out.update(a.name for a in n.names if a.name in known)
            elif isinstance(n, ast.ImportFrom):
                base = n.module or ""
                if n.level:
                    parts = pkg.split(".")
                    base = ".".join(parts[: len(parts) - n.level + 1] + ([n.module] if n.module else []))
                for a in n.names:
                    sub = f"{base}.{a.name}"
                    out.add(sub if sub in known else base)
    visit(tree.body)
    return {m for m in out if m in known and m != name}


def test_no_import_circle():
    mods = _modules()
    known = set(mods)
    graph = {m: _import_time_edges(m, p, known) for m, p in mods.items()}
    state: dict[str, int] = {}
    path: list[str] = []

    def walk(m: str) -> list[str] | None:
        state[m] = 1
        path.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return path[path.index(n):] + [n]
            if n not in state and (cyc := walk(n)):
                return cyc
        state[m] = 2
        path.pop()
        return None

    for m in sorted(graph):
        if m not in state and (cycle := walk(m)):
            pytest.fail("import circle: " + " -> ".join(cycle))


def _cl_defines() -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for p in runtime.kernel_dir().glob("*.[ch]*"):
        for m in re.finditer(r"^\s*#\s*define\s+([A-Z][A-Z0-9_]*)\s+\(?-?[0-9][0-9.eEfFuU]*\)?\s*(//.*)?$",
                             p.read_text(), re.M):
            out.setdefault(m.group(1), set()).add(p.name)
    return out


def test_no_constant_defined_on_both_sides():
    """A number Python and OpenCL share is written once, in Python, and passed as -D."""
    cl_defs = _cl_defines()
    both = []
    for name, p in _modules().items():
        for m in re.finditer(r"^([A-Z][A-Z0-9_]*)\s*(?::[^=]+)?=\s*-?[0-9][0-9._eE]*\s*(#.*)?$",
                             p.read_text(), re.M):
            if m.group(1) in cl_defs:
                both.append(f"{m.group(1)} ({name}; {', '.join(sorted(cl_defs[m.group(1)]))})")
    assert not both, "defined in Python and in a kernel file: " + "; ".join(both)


FIGURE = re.compile(r"[0-9]+(\.[0-9]+)? ?ms\b|\b[0-9]+\.[0-9]+x\b")


def test_no_measured_figures_in_code():
    """Figures go stale in comments; they belong in the benchmark's output (docs/pocl.md has
    the platform facts comments point to)."""
    files = [p for name, p in _modules().items() if not name.startswith("gpgpu_fx.bench")]
    files += sorted(runtime.kernel_dir().glob("*.[ch]*"))
    hits = [f"{p.name}:{i}: {line.strip()}" for p in files
            for i, line in enumerate(p.read_text().splitlines(), 1) if FIGURE.search(line)]
    assert not hits, "measured figures in code:\n" + "\n".join(hits)


def test_kernels_take_at_most_a_dozen_arguments():
    """Longer argument lists are grouped into records with named fields (MlaaPass,
    CellParams, SSAO's camera record)."""
    long = []
    for p in sorted(runtime.kernel_dir().glob("*.cl")):
        text = re.sub(r"/\*.*?\*/|//[^\n]*", "", p.read_text(), flags=re.S)
        for m in re.finditer(r"\bkernel\s+void\s+(\w+)\s*\((.*?)\)\s*\{", text, re.S):
            n = len([a for a in m.group(2).split(",") if a.strip()])
            if n > 12:
                long.append(f"{p.name}:{m.group(1)} ({n})")
    assert not long, "kernels with more than 12 arguments: " + ", ".join(long)
