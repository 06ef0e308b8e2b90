"""Host-side workflows of rockfrag, one folder per layer (docs/architecture.md):
core < scene < run < sweep < analysis < present < studies < cli; a module imports only
its own layer and the ones below. Never imports ``yade``: YADE runs as a subprocess on a
generated script.
"""
__version__ = "0.1.0"
