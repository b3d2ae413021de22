"""Model constants that a kernel and its numpy reference both use, written once.

The effects pass them to the kernels as ``-D`` build options and the references import them
from here, so neither side restates the other's numbers and neither imports the other.
"""

from __future__ import annotations

# MLAA, mode "fit": a step with nothing beyond it (a bump, a dash's end) fades over this
# many pixels at most
MLAA_BUMP_LENGTH = 2.0
