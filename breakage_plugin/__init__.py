"""The breakage model: energy criterion, progeny size distribution, fragment geometry.

Pure numpy/scipy (no YADE import), so it runs on the host and inside YADE.
"""
from .materials import TN_SIZES, Material, as_material, data_dir, known_materials, load_material

__all__ = ["TN_SIZES", "Material", "as_material", "data_dir", "known_materials", "load_material"]
