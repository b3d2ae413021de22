"""Sample images shipped with gpgpu_fx (found through importlib.resources)."""
