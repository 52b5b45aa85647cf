"""Example robot and task files (TOML)."""
