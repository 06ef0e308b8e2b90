"""Code that drives LIGGGHTS (Debian's python3.11: stdlib, numpy 1.24, scipy 1.10, ctypes to libliggghts.so.3).

The second engine beside ``yade_scripts/``: the same run directory in (params.json, bed.npz), the
same tables and VTK series out, the same breakage model (``breakage_plugin``) applied between
LIGGGHTS steps from Python. Imports only the pure modules of ``yade_scripts`` (those that never
import ``yade``: registry, draws, shapes, vtk_xml, output_record, breakage.ledger,
breakage.clump_geometry, breakage.clip); never host-only packages. docs/engines.md.
"""
