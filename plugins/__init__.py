"""The built-in plugins of emsbench: strategies, drive cycles and vehicles.

Each module here is an ordinary plugin, named in the ``emsbench``
entry-point group of emsbench's own ``pyproject.toml`` and found exactly as
a third-party plugin is; emsbench itself never imports them by name.
"""
