"""Hook specifications: the contract between emsbench and its plugins.

A plugin is a module named in the ``emsbench`` entry-point group of its
distribution's ``pyproject.toml``::

    [project.entry-points.emsbench]
    my_plugin = "my_package.my_plugin"

and implementing any of the hooks below with :data:`emsbench.hookimpl`::

    from emsbench import hookimpl

    @hookimpl
    def register_strategies(register):
        register(MyStrategy)

Each hook receives a ``register`` callable bound to one typed registry
(:mod:`emsbench.registry`); it keys every item on its name, refuses
duplicates and records the plugin, distribution and version the item came
from.  The built-in strategies, cycles and vehicles are registered through
exactly these hooks.  As usual with pluggy, an implementation may accept
fewer arguments than its specification, so hooks can gain arguments without
breaking existing plugins.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from os import PathLike
from typing import TYPE_CHECKING, Any, Protocol

from emsbench import hookspec

if TYPE_CHECKING:  # pragma: no cover
    from emsbench.cycles import Cycle
    from emsbench.strategy import Strategy
    from emsbench.vehicle import Vehicle

CycleLoader = Callable[[], "Cycle"]
"""Builds a cycle on demand: ``loader() -> Cycle``."""

VehicleLoader = Callable[["Mapping[str, Any] | None"], "Vehicle"]
"""Builds a vehicle on demand: ``loader(overrides) -> Vehicle``."""


class RegisterStrategy(Protocol):
    """Type of the ``register`` argument of :func:`register_strategies`."""

    def __call__(self, strategy_class: type[Strategy], /) -> None: ...


class RegisterCycle(Protocol):
    """Type of the ``register`` argument of :func:`register_cycles`."""

    def __call__(self, name: str, loader: CycleLoader, description: str = "") -> None: ...


class RegisterVehicle(Protocol):
    """Type of the ``register`` argument of :func:`register_vehicles`."""

    def __call__(self, name: str, path_or_loader: str | PathLike | VehicleLoader,
                 description: str = "") -> None: ...


@hookspec
def register_strategies(register: RegisterStrategy) -> None:
    """register_strategies(register)

    Register energy management strategies.

    Call ``register(StrategyClass)`` once per class.  The class must subclass
    :class:`emsbench.Strategy`, set a unique lower_snake_case ``name`` (the
    key users type, e.g. ``--strategy my_ems``), a one-line ``summary``, and
    an ``Options`` subclass of :class:`emsbench.strategy.StrategyOptions`
    (the default takes no options).  Register the class, not an instance:
    emsbench instantiates it with the user's validated options.

    Parameters
    ----------
    register
        ``register(strategy_class)``; raises :class:`emsbench.errors.InputError`
        for a name registered before (naming both plugins) or a class that
        breaks the contract above.
    """


@hookspec
def register_cycles(register: RegisterCycle) -> None:
    """register_cycles(register)

    Register drive cycles.

    Call ``register(name, loader, description="")`` once per cycle, where
    ``loader()`` takes no arguments and returns an :class:`emsbench.cycles.Cycle`.
    Loaders are called only when the cycle is used, so registering is cheap
    however large the data.  ``name`` is what users type (``--cycle NAME``,
    route specs such as ``"NAME*2+udds"``): it must be unique and must not
    contain whitespace, ``+`` or ``*``.

    Parameters
    ----------
    register
        ``register(name, loader, description="")``; raises
        :class:`emsbench.errors.InputError` for a name registered before
        (naming both plugins) or an invalid name or loader.
    """


@hookspec
def register_vehicles(register: RegisterVehicle) -> None:
    """register_vehicles(register)

    Register vehicle parameter sets.

    Call ``register(name, path_or_loader, description="")`` once per vehicle.
    ``path_or_loader`` is either the path of a vehicle YAML file (read with
    :func:`emsbench.vehicle.load_vehicle` when the vehicle is used) or a
    callable ``loader(overrides) -> Vehicle``, where ``overrides`` is a
    mapping of parameter overrides or ``None``.  ``name`` must be unique
    and must not contain whitespace.

    Parameters
    ----------
    register
        ``register(name, path_or_loader, description="")``; raises
        :class:`emsbench.errors.InputError` for a name registered before
        (naming both plugins) or an invalid name, path or loader.
    """
