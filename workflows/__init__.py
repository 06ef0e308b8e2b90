"""Host-side workflows: scene specs, script generation, runs, sweeps, analysis, figures.

Never imports ``yade``: YADE runs as a subprocess on a generated script.
"""
__version__ = "0.1.0"

# Analysis (issue 5): reading run outputs and the breakage indices of paper Eq. 12.
from .reading import read_fragments  # noqa: E402
from .breakage_metrics import potential_breakage, relative_breakage  # noqa: E402
