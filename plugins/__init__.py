"""arlkit's built-in plugins, imported as ``arlkit_plugins``.

Each module here is one plugin, listed under ``[project.entry-points."arlkit"]`` in
``pyproject.toml`` and loaded through that entry point, exactly as a third-party plugin is.
"""

__all__: list[str] = []  # each module is imported on its own (a plugin, or the viewer's parts)
