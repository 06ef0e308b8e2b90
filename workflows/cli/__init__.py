"""Layer 8, cli: ``rockfrag`` and one module per sub-command (docs/architecture.md).

Command modules import the layers below inside their ``main`` so that ``rockfrag --help``
starts without loading pandas, matplotlib or Dask.
"""
from .main import build_parser, main

__all__ = ["build_parser", "main"]
