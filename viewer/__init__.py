"""The Rerun tree inspector, imported as ``arlkit_viewer``."""
