"""Code that runs inside YADE (Debian's Python: stdlib, numpy 1.24, scipy 1.10 only).

Scene builders, engines, the breakage callback glue and output writers. Never
imports host-only packages (pandas, pyvista, matplotlib, workflows).
"""
