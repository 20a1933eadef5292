"""emsbench: energy management strategies for plug-in hybrids, compared on one model.

Units convention: identifiers carry an SI unit suffix (``speed_mps``,
``torque_nm``, ``power_w``, ``energy_j``, ``omega_radps``, ``time_s``,
``mass_kg``, ``fuel_g``); ``soc`` is a fraction in [0, 1].

The Python API (:mod:`emsbench.api`) is here at the top: :func:`solve`,
:func:`run_study`, :func:`open_results` and :class:`InputError`.  They are
imported on first use, so that ``import emsbench`` (which every plugin does
for ``hookimpl``) stays light.
"""

PROJECT_NAME = "emsbench"

_API = {"solve": "emsbench.api", "run_study": "emsbench.api", "open_results": "emsbench.api",
        "InputError": "emsbench.errors", "EmsbenchError": "emsbench.errors", "InfeasibleError": "emsbench.errors"}

__all__ = ["EmsbenchError", "InfeasibleError", "InputError", "PROJECT_NAME", "__version__", "hookimpl", "hookspec",
           "open_results", "run_study", "solve"]


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(PROJECT_NAME)
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "0+unknown"


def _marker(kind: str):
    import pluggy

    return getattr(pluggy, kind)(PROJECT_NAME)


#: names made when first used, so that ``import emsbench`` imports nothing (the command line is then
#: ready for Ctrl-C almost at once, see ``emsbench.__main__``)
_MADE = {"__version__": _version, "hookspec": lambda: _marker("HookspecMarker"),
         "hookimpl": lambda: _marker("HookimplMarker")}


def __getattr__(name: str):
    """The API's names, imported when first used (PEP 562)."""
    if name in _MADE:
        value = globals()[name] = _MADE[name]()
        return value
    if name in _API:
        from importlib import import_module

        value = getattr(import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API) | set(_MADE))
