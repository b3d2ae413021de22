"""Calibrate SSAO's internals on one set of scenes and report on another.

The fitted internals of :func:`gpgpu_fx.ssao` (:class:`gpgpu_fx.effects.ssao.Tuning`: the
thickness model, the step spacing, the radius multiplier, the default intensity and tone
curve) are fitted, as XeGTAO tuned its constants against a path-traced reference, to
ray-traced AO with the same ray length, on the **fit part**:

* the ``fit`` split of the random analytic scenes (:mod:`gpgpu_fx.scenes.random_scenes`:
  clutter, floating objects, thin structures, concave corners, mixed; random cameras;
  ray lengths from a quarter of to five times the object size), their truth traced by
  :func:`gpgpu_fx.scenes.gbuffer.trace_ao`;
* the Cycles G-buffers of the scenes in ``FIT_CYCLES`` (``benchmarks/cycles_scenes.py``
  renders them at several AO distances, and the shared Blender scene), against Cycles' own
  AO pass.

It reports on the **unseen part**, made of other scenes: the ``validation`` split of the
random scenes (other geometries, not re-renders), the sphere resting on a plane with rays
3.3 times its radius (its floor has a closed form), and every other Cycles G-buffer found
(``../shared/data/blender``'s validation scenes, the other rendered scenes), each beside
the screen-space ceiling ``benchmarks/ssao_ceiling.py --cycles`` measured for it. The
shared Blender scene (``shared_gbuffer``) belongs to the fit part and is reported on its
own. Nothing of the unseen part enters the fit.

    python -m gpgpu_fx.calibrate --evaluate            # the unseen part, current tuning
    python -m gpgpu_fx.calibrate --write               # fit 16 samples and every count
    python -m gpgpu_fx.calibrate --samples 16 --maxiter 200

``--write`` stores the result in ``gpgpu_fx/effects/ssao_tuning.json``, the data file the
effect reads (the loss: :func:`loss`). Output: one JSON line per result (``--evaluate`` also prints a readable table).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from .effects import ssao as fx
from .quality import correlation, rmse
from .scenes import cycles, random_scenes

BLUR = 2               # the effect's default blur: the setting users get is what is fitted
COUNTS = (4, 8, 12, 16, 20, 24, 28, 32)
# fitted again for each count from the 16-sample fit: how many slabs a side unites changes
# how dark and how thick they should be
PER_COUNT = ("intensity", "contrast", "thick_max", "spacing")
# Cycles scenes of the fit part (every AO distance); the shared Blender scene is one of
# them (its bar is a figure of the fit, not of unseen data)
FIT_CYCLES = ("floaters", "rings", "cellar", "shared_gbuffer")
SHARED = "shared_gbuffer"
ANALYTIC = dict(per_kind=3, width=160, height=120, spp=1024)
_BOUNDS = dict(intensity=(0.3, 3.0), contrast=(-1.0, 1.0), radius_mult=(0.5, 2.0),
               spacing=(0.0, 1.0), thick_k=(0.25, 16.0), thick_min=(0.005, 1.0),
               flat_radius=(0.1, 100.0), thick_max=(0.01, 4.0), chord_k=(0.25, 16.0),
               chord_radius=(0.1, 100.0), link=(0.0, 8.0))


@dataclass
class Case:
    """One scene: G-buffer (view space, or world space with depth), ray length, truth and
    the pixels to compare (``mask``); ``closed`` the closed-form truth where it holds."""

    name: str
    kind: str          # "analytic" or "cycles"
    position: np.ndarray
    normal: np.ndarray
    depth: np.ndarray | None
    radius: float
    truth: np.ndarray
    mask: np.ndarray
    closed: np.ndarray | None = None
    ceiling: float | None = None  # the screen-space ceiling's correlation (Cycles)

    @property
    def random(self) -> bool:
        """One of the random analytic scenes (``fit/...``, ``validation/...``), not a named one."""
        return self.kind == "analytic" and "/" in self.name


def _analytic(c: random_scenes.Case) -> Case:
    return Case(c.name, "analytic", c.scene.position, c.scene.normal, None, c.ray_len, c.truth,
                c.mask, c.closed_form)


def _cycles(path: Path, ceil: dict) -> Case:
    g = cycles.load(path)
    return Case(g.name, "cycles", g.position, g.normal, g.depth, g.ao_distance, g.ao, g.mask,
                ceiling=ceil.get(g.name, {}).get("correlation"))


def _scene_of(name: str) -> str:
    return name.split("_ao")[0]


@lru_cache(maxsize=2)
def cycles_cases(folders: tuple[str, ...] = (), ceilings: str | None = None
                 ) -> tuple[list[Case], list[Case], list[Case]]:
    """(fit, unseen, shared) Cycles cases found in ``folders`` (default: where
    :func:`gpgpu_fx.scenes.cycles.default_folders` looks), with the ceilings of
    ``ceilings`` (default: the checkout's ``benchmarks/data/ceilings.json``)."""
    ceil = cycles.ceilings(ceilings)
    fit, unseen, shared = [], [], []
    for p in cycles.find(*(folders or cycles.default_folders())):
        c = _cycles(p, ceil)
        scene = _scene_of(c.name)
        (fit if scene in FIT_CYCLES else unseen).append(c)
        if scene == SHARED:
            shared.append(c)
    return fit, unseen, shared


@lru_cache(maxsize=2)
def analytic_cases(split: str) -> list[Case]:
    """The random analytic scenes of a split (``validation`` adds the sphere on a plane
    with rays 3.3 times its radius)."""
    cs = random_scenes.cases(split, **ANALYTIC)
    if split == "validation":
        cs = cs + [random_scenes.sphere_on_plane_case(spp=ANALYTIC["spp"])]
    return [_analytic(c) for c in cs]


def run(case: Case, tun: fx.Tuning, samples: int, blur: int = BLUR, **kw) -> np.ndarray:
    """SSAO of a case with a tuning (numpy out)."""
    return np.asarray(fx.ssao_tuned(case.position, case.normal, tun, samples=samples,
                                    radius=case.radius, depth=case.depth, blur=blur, **kw))


def score(cases: list[Case], tun: fx.Tuning, samples: int, blur: int = BLUR, **kw) -> dict:
    """RMSE and correlation per case, pooled over the random analytic scenes (the sphere on
    a plane is a bar of its own, and its 320x240 mostly easy floor would be a fifth of the
    pool's pixels), and the closed-form error where a case has one; Cycles cases also get
    their ceiling and gap."""
    out, pa, pt = {}, [], []
    for c in cases:
        ao = run(c, tun, samples, blur, **kw)
        m = c.mask
        row = dict(rmse=rmse(ao, c.truth, m), correlation=correlation(ao, c.truth, m))
        if c.closed is not None:
            cm = np.isfinite(c.closed)
            row.update(closed_rmse=rmse(ao, c.closed, cm), closed_correlation=correlation(ao, c.closed, cm))
        if c.ceiling is not None:
            row.update(ceiling=c.ceiling, gap=c.ceiling - row["correlation"])
        out[c.name] = row
        if c.random:
            pa.append(ao[m])
            pt.append(c.truth[m])
    if pa:
        a, t = np.concatenate(pa), np.concatenate(pt)
        out["analytic pooled"] = dict(rmse=rmse(a, t), correlation=correlation(a, t))
    gaps = [v["gap"] for v in out.values() if "gap" in v]
    if gaps:
        out["cycles gaps"] = dict(max=max(gaps), median=float(np.median(gaps)))
    return out


def loss(e: dict, cases: list[Case]) -> float:
    """The fit's objective: each term on the scale of its bar (issue 14: pooled analytic
    RMSE 0.05; a Cycles scene's correlation within 0.05 of what screen space allows), so
    neither part outweighs the other by its pixel count: (pooled analytic RMSE / 0.05)^2,
    half of (worst analytic scene's RMSE / 0.1)^2, and the mean over the Cycles scenes of
    ((1 - correlation) / s)^2 + (max(0, ceiling - correlation) / 0.05)^2, s = max(0.05, 1 -
    the scene's ceiling): the first term on the scale of what screen space reaches there (in
    an interior with rays as long as the room Cycles stays far whatever the method, and that
    scene must not outweigh the rest), the second the bar's own, the gap to the ceiling."""
    an = [e[c.name]["rmse"] for c in cases if c.kind == "analytic"]
    cy = [(e[c.name]["correlation"], c.ceiling or 1.0) for c in cases if c.kind == "cycles"]
    val = 0.0
    if an:
        val += (e["analytic pooled"]["rmse"] / 0.05) ** 2 + 0.5 * (max(an) / 0.1) ** 2
    if cy:
        val += float(np.mean([((1 - c) / max(0.05, 1 - ceil)) ** 2 + (max(0.0, ceil - c) / 0.05) ** 2
                              for c, ceil in cy]))
    return val


def fit_part(folders: tuple[str, ...] = (), ceilings: str | None = None) -> list[Case]:
    """The cases the calibration fits on."""
    return analytic_cases("fit") + cycles_cases(folders, ceilings)[0]


def unseen_part(folders: tuple[str, ...] = (), ceilings: str | None = None) -> list[Case]:
    """The cases it reports on (the shared scene apart)."""
    return analytic_cases("validation") + cycles_cases(folders, ceilings)[1]


def fit(samples: int, names: tuple[str, ...], start: fx.Tuning, cases: list[Case],
        maxiter: int = 300) -> tuple[fx.Tuning, dict, int]:
    """Nelder-Mead fit of the ``names`` fields of ``start`` for one sample count."""
    from scipy.optimize import minimize

    x0 = np.array([getattr(start, k) for k in names], float)

    def f(v):
        kw = dict(zip(names, (float(a) for a in v)))
        if any(not lo <= kw[k] <= hi for k, (lo, hi) in _BOUNDS.items() if k in kw):
            return 10.0
        if kw.get("thick_min", start.thick_min) > kw.get("thick_max", start.thick_max):
            return 10.0
        return loss(score(cases, start.replace(**kw), samples), cases)

    res = minimize(f, x0, method="Nelder-Mead",
                   options=dict(maxiter=maxiter, xatol=2e-3, fatol=1e-7, initial_simplex=_simplex(x0)))
    tun = start.replace(**{k: round(float(v), 4) for k, v in zip(names, res.x)})
    return tun, score(cases, tun, samples), int(res.nfev)


def _simplex(x0: np.ndarray) -> np.ndarray:
    """A starting simplex of 15% steps (5% of the range for values near 0)."""
    pts = [x0]
    for i in range(len(x0)):
        p = x0.copy()
        p[i] = p[i] * 1.15 if abs(p[i]) > 0.05 else p[i] + 0.05
        pts.append(p)
    return np.array(pts)


def _short(e: dict) -> dict:
    return {k: {m: round(float(x), 4) for m, x in v.items()} for k, v in e.items()}


def write_table(results: dict[tuple[int, bool], fx.Tuning], about: dict) -> Path:
    """Write the data file the effect reads (``ssao_tuning.json`` beside it)."""
    path = Path(str(resources.files("gpgpu_fx.effects").joinpath(fx.TUNING_FILE)))
    data = dict(about=about, front={}, back={})
    for (s, back), tun in sorted(results.items()):
        data["back" if back else "front"][str(s)] = {k: getattr(tun, k) for k in fx.Tuning.FITTED}
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    tmp.replace(path)
    fx.tuning_table.cache_clear()
    return path


def _print_table(title: str, e: dict) -> None:
    print(title)
    for k, v in e.items():
        cells = "  ".join(f"{m} {x:.3f}" for m, x in v.items())
        print(f"  {k:28s} {cells}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Fit SSAO's internals on the fit part (random analytic "
                                 "scenes, some Cycles scenes) and report the unseen part.",
                                 epilog="example: python -m gpgpu_fx.calibrate --evaluate")
    ap.add_argument("--evaluate", action="store_true", help="only report the current tuning on the "
                    "unseen part, per scene and pooled (no fit)")
    ap.add_argument("--samples", type=int, nargs="*", default=None,
                    help="sample counts (default: 16 for --evaluate, every count for a fit)")
    ap.add_argument("--maxiter", type=int, default=300, help="Nelder-Mead iterations at 16 samples (300)")
    ap.add_argument("--write", action="store_true", help="write the fitted tuning to the data file")
    ap.add_argument("--cycles", nargs="*", default=[], metavar="DIR",
                    help="folders with Cycles G-buffers (default: ../shared/data/blender, "
                         "benchmarks/data/cycles, $GPGPU_FX_CYCLES_DIR)")
    ap.add_argument("--ceilings", default=None, metavar="JSON",
                    help="the ceiling benchmark's results (default: benchmarks/data/ceilings.json)")
    ap.add_argument("--blur", type=int, default=BLUR, help=f"blur of the evaluated call ({BLUR})")
    a = ap.parse_args(argv)
    folders = tuple(a.cycles)
    if a.evaluate:
        cases = unseen_part(folders, a.ceilings)
        shared = cycles_cases(folders, a.ceilings)[2]
        for s in a.samples or [16]:
            tun = fx.tuning(s)
            e = score(cases + shared, tun, s, a.blur)
            _print_table(f"unseen part, {s} samples, blur {a.blur}, tuning as shipped", e)
            print(json.dumps(dict(samples=s, blur=a.blur, unseen=_short(e))), flush=True)
        return 0
    cases = fit_part(folders, a.ceilings)
    if not any(c.kind == "cycles" for c in cases):
        print("calibrate: no Cycles scene of the fit part found (FIT_CYCLES); fitting the "
              "analytic part only", file=sys.stderr)
    counts = a.samples or list(COUNTS)
    results: dict[tuple[int, bool], fx.Tuning] = {}
    t0 = time.time()
    base, e16, n = fit(16, fx.Tuning.FITTED, fx.tuning(16), cases, a.maxiter)
    results[(16, False)] = base
    print(json.dumps(dict(samples=16, tuning={k: getattr(base, k) for k in fx.Tuning.FITTED},
                          fit=_short(e16), evaluations=n, seconds=round(time.time() - t0))), flush=True)
    for s in counts:
        if s == 16:
            continue
        tun, e, n = fit(s, PER_COUNT, base, cases, max(60, a.maxiter // 3))
        results[(s, False)] = tun
        print(json.dumps(dict(samples=s, tuning={k: getattr(tun, k) for k in fx.Tuning.FITTED},
                              fit=_short(e), evaluations=n)), flush=True)
    # with the back-face buffer the thickness is exact instead of estimated; the other
    # internals are those of 16 samples
    results[(16, True)] = base
    if a.write:
        about = dict(fitted_on=dict(analytic=f"random_scenes fit split {ANALYTIC}",
                                    cycles=sorted(c.name for c in cases if c.kind == "cycles")),
                     blur=BLUR, command="python -m gpgpu_fx.calibrate --write",
                     loss="(pooled analytic RMSE / 0.05)^2 + 0.5 (worst analytic RMSE / 0.1)^2 + "
                          "mean over Cycles scenes ((1 - correlation) / max(0.05, 1 - ceiling))^2 + "
                          "(max(0, ceiling - correlation) / 0.05)^2")
        print(f"calibrate: wrote {write_table(results, about)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
