"""Calibrate SSAO against ray-traced ambient occlusion.

As XeGTAO tuned its constants against a 512-spp path-traced reference, this fits the
article's ``intensity``, ``scale`` and ``bias`` plus the refinements (radius multiplier,
occluder distance cutoff and its falloff, final contrast) so that ``ssao(P, N,
radius=R)`` approximates ray-traced AO with rays of length R, on the analytic scenes of
:mod:`gpgpu_fx.scenes.gbuffer` (sphere on a plane, wall, corner, boxes before a wall),
one parameter set per sample count (and one for the back-face buffer). Objective: the
pooled squared error over all foreground pixels of all scenes, plus half the worst
scene's, plus a small term in the worst scene's (1 - correlation).

The fit uses one rendering (:data:`FIT`: 192x144, ray seed 7); :data:`HOLDOUT` (160x120,
ray seed 11: other pixels, other noise, other screen radii) is never fitted and is what
the tests' accuracy bar reads, so the recorded error is not the fit's own.

``python -m gpgpu_fx.calibrate`` prints the fit at 16 samples and its error on both sets;
``--samples 4 8 12 16 20 24 28 32`` (and ``--samples 16 --back``) fits every count: the
SLICE_PARAMS table committed in :mod:`gpgpu_fx.effects.ssao` (the default estimator's);
``--estimator article`` fits (or evaluates) PARAMS, the article's sum; ``--evaluate``
prints the current defaults' error only; ``--extra radius_power`` adds that parameter to the fit;
``--loss bar`` weighs the worst scene's RMSE and (1 - correlation) alike (the bar is per
scene).
"""

from __future__ import annotations

import argparse
import json
from functools import lru_cache

import numpy as np

from .effects import ssao as fx
from .quality import correlation, rmse
from .scenes import gbuffer

RAY_LEN = 1.0
FIT = dict(width=192, height=144, spp=256, seed=7)
HOLDOUT = dict(width=160, height=120, spp=256, seed=11)
NAMES = ("intensity", "scale", "bias", "radius_mult", "cutoff", "falloff", "contrast")
# parameters a fit may add to NAMES (--extra); evaluate() passes any of them through
EXTRA = ("radius_power",)
_BOUNDS = dict(radius_power=(0.25, 4.0))


@lru_cache(maxsize=4)
def dataset(width: int = 192, height: int = 144, spp: int = 256, seed: int = 7,
            ray_len: float = RAY_LEN):
    """The analytic scenes with their ray-traced AO (cached per process)."""
    scenes = gbuffer.all_scenes(width, height)
    return [(sc, gbuffer.trace_ao(sc, ray_len, spp=spp, seed=seed)) for sc in scenes]


def holdout():
    """The held-out set (never fitted): another resolution and ray seed."""
    return dataset(**HOLDOUT)


def evaluate(params: dict, samples: int = 16, data=None, back: bool = False, **kw) -> dict:
    """RMSE and correlation per scene for SSAO with ``params`` (any of NAMES; missing ones
    take the calibrated defaults), and over all scenes together."""
    data = data or dataset()
    out = {}
    allp, allt = [], []
    for sc, truth in data:
        ao = fx.ssao(sc.position, sc.normal, samples=samples, radius=RAY_LEN,
                     back_position=sc.back_position if back else None,
                     **{k: params[k] for k in NAMES + EXTRA + ("estimator",) if k in params}, **kw)
        m = sc.valid
        out[sc.name] = dict(rmse=rmse(ao, truth, m), correlation=correlation(ao, truth, m))
        allp.append(ao[m])
        allt.append(truth[m])
    p, t = np.concatenate(allp), np.concatenate(allt)
    out["all"] = dict(rmse=rmse(p, t), correlation=correlation(p, t))
    return out


def _loss(e: dict, kind: str = "pooled") -> float:
    """"pooled": pooled squared error + half the worst scene's + a small term in the worst
    scene's (1 - correlation). "bar": the bar is per scene (RMSE <= 0.05, correlation
    >= 0.95), so the worst scene's RMSE and (1 - correlation) weigh alike, on their
    bars' scales, plus the pooled error."""
    per = [v for k, v in e.items() if k != "all"]
    worst_r = max(v["rmse"] for v in per)
    worst_c = max(1 - v["correlation"] for v in per)
    if kind == "bar":
        return e["all"]["rmse"] ** 2 + worst_r ** 2 + worst_c ** 2
    return e["all"]["rmse"] ** 2 + 0.5 * worst_r ** 2 + 0.02 * worst_c ** 2


_START = dict(radius_power=1.0)


def fit(samples: int = 16, data=None, start: dict | None = None, maxiter: int = 400,
        back: bool = False, extra: tuple[str, ...] = (), loss_kind: str = "pooled",
        fixed: dict | None = None, estimator: str = fx.DEFAULT_ESTIMATOR) -> dict:
    """Nelder-Mead fit of NAMES (plus ``extra`` of EXTRA) for one sample count (``back``:
    with the back-face buffer), started from ``start`` (default: the current calibrated
    set); ``fixed``: parameters held at a value. ``estimator``: "slice" (the default)
    fits SLICE_PARAMS, "article" PARAMS."""
    from scipy.optimize import minimize

    data = data or dataset()
    fixed = dict(fixed or {}, estimator=estimator)
    names = tuple(k for k in NAMES + tuple(extra) if k not in fixed)
    s0 = dict(fx.calibrated(samples, back, estimator), **(start or {}))
    x0 = np.array([s0.get(k, _START.get(k, 0.0)) for k in names], float)
    if "falloff" in names:
        x0[names.index("falloff")] = min(x0[names.index("falloff")], 0.9)  # inside the box

    def loss(v):
        p = dict(zip(names, (float(a) for a in v)), **fixed)
        if (p["intensity"] <= 0 or p["scale"] < 0 or p["radius_mult"] <= 0.05 or not 0 <= p["bias"] < 0.9
                or p["cutoff"] < 0.3 or not 0 <= p["falloff"] <= 1 or not -1 <= p["contrast"] <= 1):
            return 10.0
        if any(not lo <= p[k] <= hi for k, (lo, hi) in _BOUNDS.items() if k in p):
            return 10.0
        return _loss(evaluate(p, samples, data, back), loss_kind)

    res = minimize(loss, x0, method="Nelder-Mead",
                   options=dict(maxiter=maxiter, xatol=1e-3, fatol=1e-7))
    params = dict({k: round(float(v), 4) for k, v in zip(names, res.x)}, **fixed)
    params.pop("estimator", None)
    ev = dict(params, estimator=estimator)
    return dict(params=params, fit=evaluate(ev, samples, data, back),
                holdout=evaluate(ev, samples, holdout(), back),
                evaluations=int(res.nfev))


def _short(e: dict) -> dict:
    return {k: (round(v["rmse"], 4), round(v["correlation"], 4)) for k, v in e.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Fit SSAO's parameters to ray-traced AO on the "
                                 "analytic scenes and print the fit with its error on the fitted "
                                 "and the held-out set.",
                                 epilog="example: python -m gpgpu_fx.calibrate --samples 24")
    ap.add_argument("--samples", type=int, nargs="*", default=[16],
                    help="sample counts to fit (default 16)")
    ap.add_argument("--back", action="store_true", help="fit the back-face variant")
    ap.add_argument("--maxiter", type=int, default=400, help="Nelder-Mead iterations (400)")
    ap.add_argument("--extra", nargs="*", default=[], choices=EXTRA,
                    help="also fit these parameters (default: none)")
    ap.add_argument("--loss", choices=("pooled", "bar"), default="pooled",
                    help="objective (see _loss; default pooled)")
    ap.add_argument("--estimator", choices=("article", "slice"), default=fx.DEFAULT_ESTIMATOR,
                    help="occlusion estimator to fit (SLICE_PARAMS / PARAMS; default "
                         f"{fx.DEFAULT_ESTIMATOR})")
    ap.add_argument("--evaluate", action="store_true",
                    help="only print the current defaults' error (no fit)")
    a = ap.parse_args(argv)
    est = dict(estimator=a.estimator)
    for s in a.samples:
        cur = dict(fit=_short(evaluate(est, s, back=a.back)),
                   holdout=_short(evaluate(est, s, holdout(), a.back)))
        if a.evaluate:
            print(json.dumps(dict(samples=s, back=a.back, estimator=a.estimator, current=cur)))
            continue
        res = fit(s, maxiter=a.maxiter, back=a.back, extra=tuple(a.extra), loss_kind=a.loss,
                  estimator=a.estimator)
        print(json.dumps(dict(samples=s, back=a.back, estimator=a.estimator, current=cur,
                              params=res["params"],
                              fit=_short(res["fit"]), holdout=_short(res["holdout"]),
                              evaluations=res["evaluations"])), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
