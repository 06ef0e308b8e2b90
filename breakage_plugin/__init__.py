"""The breakage model: energy criterion, progeny size distribution, fragment geometry.

Pure numpy/scipy (no YADE import), so it runs on the host and inside YADE.
"""
from .materials import TN_SIZES, Material, as_material, data_dir, known_materials, load_material
from .size_law import SIZE_LAWS, SizeLaw, as_size_law  # Emin(d) and the size factor of S (Eqs. 6, 8, 9)
from .criterion import (  # breakage criterion (paper Eqs. 6-9), damage, strength per body
    DEFAULT_T10_RULE, EMIN_SCALINGS, T10_RULES, DamageHistory, StressOutcome, accumulate_damage, breakage_probability, breakage_t10,
    damage_after_event, excess_probability, excess_t10, min_specific_energy, stressing_outcome, t10,
)
from . import events  # stressing events of a body's contact history (any engine)

#: the names of the modules that need scipy, imported on first use (``rockfrag --help`` and the
#: scene specs need none of them): name -> its module
_LAZY = {
    **dict.fromkeys(("tn", "progeny_passing", "progeny_table", "tail_exponent", "ultimate_passing"), "progeny"),
    **dict.fromkeys(("FragmentSample", "sample_fragment_volumes"), "sampling"),  # fragment volumes, progeny curve
    **dict.fromkeys(("check_convex_polyhedron", "polyhedron_centroid", "polyhedron_halfspaces", "polyhedron_volume",
                     "shrink_about_centroid"), "geometry"),  # convex polyhedron helpers (Qhull)
    "laguerre_cells": "laguerre",  # power cells clipped to a convex parent (Eq. 11)
    **dict.fromkeys(("Fragmentation", "fragment_polyhedron", "sample_points_in_parent"), "fragmentation"),
}
_LAZY_MODULES = ("progeny", "sampling", "geometry", "laguerre", "fragmentation", "validation")


def __getattr__(name):
    """The names of :data:`_LAZY` and those modules themselves, imported when first asked for."""
    import importlib

    if name in _LAZY_MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    if name in _LAZY:
        value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")



__all__ = ["TN_SIZES", "Material", "as_material", "data_dir", "known_materials", "load_material"]
__all__ += ["SIZE_LAWS", "SizeLaw", "as_size_law"]
__all__ += ["EMIN_SCALINGS", "DamageHistory", "StressOutcome", "accumulate_damage", "breakage_probability",
            "damage_after_event", "excess_probability", "excess_t10", "min_specific_energy", "stressing_outcome",
            "t10", "T10_RULES", "DEFAULT_T10_RULE", "breakage_t10"]
__all__ += ["tn", "progeny_passing", "progeny_table", "tail_exponent", "ultimate_passing"]
__all__ += ["FragmentSample", "sample_fragment_volumes"]
__all__ += ["check_convex_polyhedron", "polyhedron_centroid", "polyhedron_halfspaces", "polyhedron_volume",
            "shrink_about_centroid", "laguerre_cells", "Fragmentation", "fragment_polyhedron",
            "sample_points_in_parent"]
