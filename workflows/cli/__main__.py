"""``python -m workflows.cli``: the same as ``rockfrag``."""
import sys

from .main import main

sys.exit(main())
