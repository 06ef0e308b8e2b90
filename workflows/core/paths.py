"""Where the repository is: generated scripts put it on YADE's ``sys.path``."""
from __future__ import annotations

from pathlib import Path

#: the repository root (holds workflows/, yade_scripts/, breakage_plugin/, data/)
REPO_ROOT = Path(__file__).resolve().parents[2]
