"""Speed-vs-accuracy benchmark harness.

Each effect adds a module ``gpgpu_fx/bench/<effect>.py`` with a function decorated by
:func:`register_bench`; it gets a :class:`BenchContext` (size, repeats, peers found) and
returns :class:`BenchRecord` rows: one per setting, with device time, end-to-end time and
error against the effect's reference or ground truth. Baselines (the numpy reference,
OpenCV, FastNoise Lite...) are rows too, measured in the same run, so every figure can be
read as a ratio. ``gpgpu-fx bench`` prints the table and draws the charts.
"""

from __future__ import annotations

import importlib
import json
import math
import pkgutil
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

from ..errors import UsageError


@dataclass
class BenchRecord:
    """One measured setting of one effect (or a baseline)."""

    effect: str
    setting: str
    device_ms: float | None = None
    e2e_ms: float | None = None
    error: float | None = None
    error_name: str = ""
    baseline: bool = False
    extra: dict = field(default_factory=dict)
    higher_is_better: bool = False  # the error axis is a gain (up = better)
    # charts with many settings colour points by ``group`` (a noise type, say) and pick the
    # marker by ``variant`` (a fractal), so the legend stays short
    group: str = ""
    variant: str = ""


@dataclass
class FailureSeries:
    """A failure-mode curve (x against y), charted per effect."""

    effect: str
    title: str
    x_label: str
    y_label: str
    series: dict[str, tuple[list[float], list[float]]]
    log_x: bool = False
    log_y: bool = False


@dataclass
class BenchContext:
    """What a bench function is told."""

    width: int = 3840
    height: int = 2160
    repeat: int = 7
    quick: bool = False
    failures: list[FailureSeries] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def peer(self, module: str):
        """Import an optional peer library (cv2, pyfastnoiselite); None when absent."""
        try:
            return importlib.import_module(module)
        except Exception:  # noqa: BLE001 - a broken optional peer is just absent
            return None


BenchFn = Callable[[BenchContext], list[BenchRecord]]
_BENCHES: dict[str, BenchFn] = {}


def register_bench(name: str) -> Callable[[BenchFn], BenchFn]:
    """Decorator: register a bench function under an effect name."""

    def deco(fn: BenchFn) -> BenchFn:
        _BENCHES[name] = fn
        return fn

    return deco


def available() -> dict[str, BenchFn]:
    """All bench functions, discovered from the modules of this package."""
    for mod in pkgutil.iter_modules(__path__):
        if not mod.name.startswith("_"):
            importlib.import_module(f"{__name__}.{mod.name}")
    return dict(_BENCHES)


def names(effects: list[str] | None) -> list[str]:
    """The benches ``effects`` names (all when empty); UsageError for unknown ones."""
    benches = available()
    chosen = list(effects or sorted(benches))
    unknown = [n for n in chosen if n not in benches]
    if unknown:
        raise UsageError(f"no benchmark for {', '.join(unknown)}; available: {', '.join(sorted(benches))}")
    return chosen


def run_one(name: str, ctx: BenchContext) -> list[BenchRecord]:
    """Rows of one bench."""
    return available()[name](ctx)


def run(effects: list[str] | None, ctx: BenchContext) -> list[BenchRecord]:
    """Run the named benches (all when ``effects`` is empty) and return their rows."""
    rows: list[BenchRecord] = []
    for n in names(effects):
        rows.extend(run_one(n, ctx))
    return rows


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point beats on both time and error (lower is better;
    pass minus a gain for a higher-is-better axis)."""
    idx = []
    for i, (t, e) in enumerate(points):
        if not any((t2 <= t and e2 <= e) and (t2 < t or e2 < e) for j, (t2, e2) in enumerate(points) if j != i):
            idx.append(i)
    return idx


def write_json(rows: list[BenchRecord], ctx: BenchContext, path: str | Path) -> None:
    data = {
        "size": [ctx.width, ctx.height],
        "rows": [asdict(r) for r in rows],
        "failures": [asdict(f) for f in ctx.failures],
        "notes": ctx.notes,
    }
    from ..io import atomic_write_text

    atomic_write_text(path, json.dumps(data, indent=1, default=float))  # whole or untouched


def _time(r: "BenchRecord"):
    """A row's time on the charts: device time, else end to end."""
    return r.device_ms if r.device_ms is not None else r.e2e_ms


def _finite(v) -> bool:
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def _same_size(r: BenchRecord, ctx: BenchContext) -> bool:
    # speed rows on other content than the chart's frame (``extra["content"]``: noise,
    # grain) are not settings of the chart either
    size = r.extra.get("size")
    return (not size or sorted(size) == sorted([ctx.width, ctx.height])) and not r.extra.get("content")


def _legend(ax) -> None:
    """The legend beside the axes, in as many columns as keep it about as tall as them."""
    n = len(ax.get_legend_handles_labels()[0])
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
              ncol=max(1, -(-n // 24)))


def chart(rows: list[BenchRecord], ctx: BenchContext, path: str | Path) -> list[Path]:
    """Draw speed-vs-accuracy charts (one per effect) and failure-mode charts.

    ``path`` ending in ``.png`` gets every effect's time/error chart in one figure;
    otherwise ``path`` is a folder that gets ``<effect>.png`` and ``<effect>-failure-N.png``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    effects = list(dict.fromkeys(r.effect for r in rows))
    written: list[Path] = []

    def save(fig, p: Path) -> None:
        import io as _bytes_io

        from ..io import atomic_write_bytes

        buf = _bytes_io.BytesIO()
        # "tight" grows the canvas to hold the legends beside the axes (tight_layout cannot:
        # it only shrinks the axes, and warns when a long legend does not fit)
        fig.savefig(buf, dpi=110, format="png", bbox_inches="tight")
        plt.close(fig)
        atomic_write_bytes(p, buf.getvalue())  # whole or untouched
        written.append(p)

    def panels(eff: str) -> list[list[BenchRecord]]:
        # one panel per error measure: two measures never share a y axis. Rows timed at
        # another frame size (a speed row at 720p, say) are not settings of this chart:
        # plotting them would put them on the Pareto front unfairly
        er = [r for r in rows if r.effect == eff and _same_size(r, ctx)]
        timed = lambda r: _finite(_time(r))  # noqa: E731
        names = list(dict.fromkeys(r.error_name for r in er if _finite(r.error) and timed(r)))
        out = [[r for r in er if r.error_name == n and (timed(r) or r.extra.get("peer_line"))]
               for n in names] or [er]
        if len(out) > 1:  # baselines timed without an error go with the first measure
            out[0] += [r for r in er if not _finite(r.error) and r.error_name not in names]
        return out

    def draw(ax, eff: str, er: list[BenchRecord]) -> None:
        up = any(r.higher_is_better for r in er)
        timed = [r for r in er if _finite(_time(r))]
        scored = [r for r in timed if _finite(r.error)]
        pts = [(_time(r), r.error) for r in scored]
        front = set(pareto([(t, -e if up else e) for t, e in pts]))
        grouped = any(r.group for r in scored)
        colors = plt.get_cmap("tab10" if grouped else "tab20").colors
        groups = list(dict.fromkeys(r.group for r in timed if r.group))
        variants = list(dict.fromkeys(r.variant for r in scored if r.variant))
        marks = "ovs^DP*Xh<>"
        for i, (r, (t, e)) in enumerate(zip(scored, pts)):
            pareto_pt = i in front and not r.baseline
            if grouped:
                # colour = group, marker = variant; the legend lists each once (below)
                ax.scatter([t], [e], marker=marks[variants.index(r.variant) % len(marks)] if r.variant else "o",
                           color=colors[groups.index(r.group) % len(colors)] if r.group else "gray",
                           edgecolors="black" if pareto_pt else "none", zorder=3)
            else:
                # every point its own legend entry (colour and marker) instead of a label
                # beside it, so no two labels can overlap however close the points are
                ax.scatter([t], [e], marker="s" if r.baseline else ("D" if pareto_pt else "o"),
                           color=colors[i % len(colors)], zorder=3,
                           edgecolors="black" if pareto_pt else "none",
                           label=f"{r.setting}{' (Pareto)' if pareto_pt else ''}")
        # peers timed without an error of this measure: ticks along the time axis
        rug = [r for r in timed if not _finite(r.error)]
        if rug:
            ax.plot([_time(r) for r in rug], [0] * len(rug), "|", color="dimgray", ms=14,
                    transform=ax.get_xaxis_transform(),
                    label=f"{len(rug)} baseline(s) timed without this error (bench table)")
        if grouped:
            from matplotlib.lines import Line2D

            handles = [Line2D([], [], ls="", marker="o", color=colors[k % len(colors)], label=g)
                       for k, g in enumerate(groups)]
            handles += [Line2D([], [], ls="", marker=marks[k % len(marks)], color="gray", label=v)
                        for k, v in enumerate(variants)]
            handles += [Line2D([], [], ls="", marker="o", mfc="none", mec="black", label="Pareto front")]
            handles += ax.get_legend_handles_labels()[0]
            ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                      borderaxespad=0.0)
        # untimed peers with a figure (SMAA from its published outputs): horizontal lines
        styles = ["--", ":", "-.", (0, (5, 1))]
        lines = [r for r in er if r not in timed and _finite(r.error) and r.extra.get("peer_line")]
        for k, r in enumerate(lines):
            ax.axhline(r.error, color="dimgray", ls=styles[k % len(styles)], lw=1, label=r.setting)
        fp = sorted(pts[i] for i in front if not scored[i].baseline)
        if len(fp) > 1:
            ax.plot([p[0] for p in fp], [p[1] for p in fp], "r--", lw=1, zorder=2)
        ax.set_xlabel("time per frame (ms; device time, baselines wall)")
        names = {r.error_name for r in er if r.error_name and _finite(r.error)}
        ax.set_ylabel((" / ".join(sorted(names)) or "error") + ("  (up = better)" if up else "  (down = better)"))
        ax.set_title(f"{eff}: speed vs accuracy ({ctx.width}x{ctx.height})", fontsize=10)
        ts = [_time(r) for r in timed]
        if ts and min(ts) > 0 and max(ts) / max(min(ts), 1e-9) > 20:
            ax.set_xscale("log")
        ax.grid(alpha=0.3)
        if not grouped:
            _legend(ax)

    def draw_damage(ax, eff: str) -> bool:
        # what blurring destroys: damage on images that are already exact, against the gain
        er = [r for r in rows if r.effect == eff and _finite(r.extra.get("damage_lsb")) and _finite(r.error)]
        if not er:
            return False
        colors = plt.get_cmap("tab10").colors
        for i, r in enumerate(er):
            ax.scatter([r.extra["damage_lsb"]], [r.error], marker="s" if r.baseline else "o",
                       color=colors[i % len(colors)], zorder=3, label=r.setting)
        ax.set_xlabel("damage: RMSE on already-exact images (LSB; left = better)")
        ax.set_ylabel(" / ".join(sorted({r.error_name for r in er})) + "  (up = better)")
        ax.set_title(f"{eff}: gain against damage")
        ax.grid(alpha=0.3)
        _legend(ax)
        return True

    def has_damage(eff: str) -> bool:
        return any(r.effect == eff and _finite(r.extra.get("damage_lsb")) for r in rows)

    def effect_figure(eff: str, cells) -> None:
        # one row of panels per error measure, the damage panel beside the first
        for k, er in enumerate(panels(eff)):
            draw(cells[k][0], eff, er)
        if has_damage(eff):
            draw_damage(cells[0][1], eff)

    def shape(eff: str) -> tuple[int, int]:
        return len(panels(eff)), 2 if has_damage(eff) else 1

    if path.suffix.lower() == ".png":
        n = sum(shape(e)[0] for e in effects) or 1
        fig, axes = plt.subplots(n, 2, figsize=(15, 4.8 * n), squeeze=False, layout="constrained")
        row = 0
        for eff in effects:
            k, c = shape(eff)
            effect_figure(eff, axes[row:row + k])
            for r in range(row, row + k):
                if c == 1 or r > row:
                    axes[r][1].set_visible(False)
            row += k
        save(fig, path)
        return written
    for eff in effects:
        k, c = shape(eff)
        fig, axes = plt.subplots(k, c, figsize=(10 if c == 1 else 15, 5 * k), squeeze=False,
                                 layout="constrained")  # room for the legends beside the axes
        effect_figure(eff, axes)
        for r in range(1, k):
            if c == 2:
                axes[r][1].set_visible(False)
        save(fig, path / f"{eff}.png")
    counts: dict[str, int] = {}
    for f in ctx.failures:
        counts[f.effect] = counts.get(f.effect, 0) + 1
        fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
        for label, (xs, ys) in f.series.items():
            ax.plot(xs, ys, "o-", label=label)
        ax.set_xlabel(f.x_label)
        ax.set_ylabel(f.y_label)
        ax.set_title(f"{f.effect}: {f.title}")
        if f.log_x:
            ax.set_xscale("log")
        if f.log_y:
            ys_all = [y for _, ys in f.series.values() for y in ys if _finite(y)]
            if ys_all and min(ys_all) > 0:
                ax.set_yscale("log")
            else:  # zeros (e.g. no mismatches) stay visible; errors are never negative
                pos = [y for y in ys_all if y > 0]
                ax.set_yscale("symlog", linthresh=min(pos) if pos else 1e-9)
                ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        save(fig, path / f"{f.effect}-failure-{counts[f.effect]}.png")
    return written
