"""Building blocks below the method: errors, atomic writes, the strict schema base, TOML,
the hash grid, the version."""
