"""Constants the SSAO effect (:mod:`gpgpu_fx.effects.ssao`, ``clkernels/ssao.cl``) and its
numpy reference (:mod:`gpgpu_fx.reference.ssao`) share; the kernels get them as -D build
options, so each is written once, here."""

from __future__ import annotations

MAX_STEPS = 16      # steps per slice side: samples = 2 x steps, 4..32
LANES = 8           # pixels per work-item of ssao_main (one depth level for the eight)
MIP_Q = 5           # depth level L serves screen radii of 2^(MIP_Q + L) pixels and more
MAX_LEVELS = 6      # levels past 0 ssao_main can pick
SECTORS = 32        # sectors of a slice side's visibility bitmask (one uint's bits)
SOLID = 1e15        # thickness where nothing is known behind a surface: solid, T^2 finite
DEPTH_SIGMA = 0.05  # blur/upsample depth tolerance, a fraction of the pixel's depth
FAR_DEFAULT = 1e9   # depths at/after this are background (renderers write 1e10 for sky)
