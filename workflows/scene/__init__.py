"""Layer 2, scene: scene specifications and the generation of the scripts YADE runs.

Pure text and data: no process is started here (docs/architecture.md).
"""
