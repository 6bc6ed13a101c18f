"""arlkit's built-in plugins, imported as ``arlkit_plugins``.

Each module here is one plugin, listed under ``[project.entry-points."arlkit"]`` in
``pyproject.toml`` and loaded through that entry point, exactly as a third-party plugin is.
"""
