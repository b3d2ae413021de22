"""Sample pipeline files (TOML) shipped with gpgpu_fx."""
