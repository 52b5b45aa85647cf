"""Bundled FEA tables of the reference ModTen joint (see README.md here)."""
