"""Host-side workflows: scene specs, script generation, runs, sweeps, analysis, figures.

Never imports ``yade``: YADE runs as a subprocess on a generated script.
"""
__version__ = "0.1.0"
