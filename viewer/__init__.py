"""The Rerun tree inspector, imported as ``arlkit_viewer``."""

__all__: list[str] = []  # each module is imported on its own (a plugin, or the viewer's parts)
