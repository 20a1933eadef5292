"""emsbench: energy management strategies for plug-in hybrids, compared on one model.

Units convention: identifiers carry an SI unit suffix (``speed_mps``,
``torque_nm``, ``power_w``, ``energy_j``, ``omega_radps``, ``time_s``,
``mass_kg``, ``fuel_g``); ``soc`` is a fraction in [0, 1].
"""

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

import pluggy

PROJECT_NAME = "emsbench"

try:
    __version__ = _version(PROJECT_NAME)
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

hookspec = pluggy.HookspecMarker(PROJECT_NAME)
hookimpl = pluggy.HookimplMarker(PROJECT_NAME)

__all__ = ["PROJECT_NAME", "__version__", "hookimpl", "hookspec"]
