"""The breakage model: energy criterion, progeny size distribution, fragment geometry.

Pure numpy/scipy (no YADE import), so it runs on the host and inside YADE.
"""
from .materials import TN_SIZES, Material, as_material, data_dir, known_materials, load_material
from .size_law import SIZE_LAWS, SizeLaw, as_size_law  # Emin(d) and the size factor of S (Eqs. 6, 8, 9)
from .criterion import (  # breakage criterion (paper Eqs. 6-9), damage, strength per body
    DEFAULT_T10_RULE, EMIN_SCALINGS, FIELD_T10_RULE, T10_RULES, DamageHistory, StressOutcome, accumulate_damage, breakage_probability, breakage_t10,
    damage_after_event, excess_probability, excess_t10, min_specific_energy, stressing_outcome, t10,
)
from .progeny import tn, progeny_passing, progeny_table, tail_exponent, ultimate_passing  # t_n family (Eq. 10)
from .sampling import FragmentSample, sample_fragment_volumes  # fragment volumes from the progeny curve
from .geometry import (  # convex polyhedron helpers (Qhull)
    check_convex_polyhedron, polyhedron_centroid, polyhedron_halfspaces, polyhedron_volume, shrink_about_centroid,
)
from .laguerre import laguerre_cells  # power cells clipped to a convex parent (Eq. 11)
from .fragmentation import Fragmentation, fragment_polyhedron, sample_points_in_parent  # seeds and weights
from . import events  # stressing events of a body's contact history (any engine)

__all__ = ["TN_SIZES", "Material", "as_material", "data_dir", "known_materials", "load_material"]
__all__ += ["SIZE_LAWS", "SizeLaw", "as_size_law"]
__all__ += ["EMIN_SCALINGS", "DamageHistory", "StressOutcome", "accumulate_damage", "breakage_probability",
            "damage_after_event", "excess_probability", "excess_t10", "min_specific_energy", "stressing_outcome",
            "t10", "T10_RULES", "DEFAULT_T10_RULE", "FIELD_T10_RULE", "breakage_t10"]
__all__ += ["tn", "progeny_passing", "progeny_table", "tail_exponent", "ultimate_passing"]
__all__ += ["FragmentSample", "sample_fragment_volumes"]
__all__ += ["check_convex_polyhedron", "polyhedron_centroid", "polyhedron_halfspaces", "polyhedron_volume",
            "shrink_about_centroid", "laguerre_cells", "Fragmentation", "fragment_polyhedron",
            "sample_points_in_parent"]
