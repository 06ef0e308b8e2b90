"""Layer 3, run: the run directory (names, run.json, outputs check), the one YADE launcher,
the bed cache and ``run_scene`` (docs/architecture.md).
"""
