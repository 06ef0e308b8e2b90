"""The scene kinds, one module each; each registers its kind with ``workflows.scene.kind``."""
