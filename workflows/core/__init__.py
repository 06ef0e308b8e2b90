"""Layer 1, core: atomic writes, the repository location, constants, d_eq, CSV tables, TOML key lines.

Imports nothing of ``workflows`` above it (layers: core < scene < run < sweep < analysis
< present < studies < cli; docs/architecture.md).
"""
