"""The plugin manager and the typed registries of strategies, cycles and vehicles.

Every strategy, cycle and vehicle, built-in or third-party, comes from a
plugin module named in the ``emsbench`` entry-point group and implementing
the hooks of :mod:`emsbench.hookspecs`.  :func:`get_plugin_manager` builds
the pluggy manager; :func:`load_registries` asks every plugin to fill the
three registries; :func:`registries` caches the result for the process.

Two environment variables select plugins by entry-point name (comma
separated).  Built-ins are entry points too (``builtin_data``,
``baseline_cdcs``), so an allow-list must name them to keep them:

``EMSBENCH_DISABLE_PLUGINS``
    Entry points not to load.
``EMSBENCH_PLUGINS``
    If set, load only these entry points (empty: none).
"""

from __future__ import annotations

import functools
import importlib.metadata
import inspect
import os
import re
import sys
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Generic, TypeVar

import pluggy

from emsbench import PROJECT_NAME, hookspecs
from emsbench.errors import EmsbenchError, InputError
from emsbench.strategy import Strategy, StrategyOptions

if TYPE_CHECKING:  # pragma: no cover
    from emsbench.cycles import Cycle
    from emsbench.vehicle import Vehicle

ENV_DISABLE = "EMSBENCH_DISABLE_PLUGINS"
ENV_ALLOW = "EMSBENCH_PLUGINS"

_STRATEGY_NAME = re.compile(r"^[a-z][a-z0-9]*(_[a-z0-9]+)*$")
_DATA_NAME = re.compile(r"^[^\s+*]+$")

T = TypeVar("T")


class PluginWarning(UserWarning):
    """A plugin could not be loaded or failed while registering; it was skipped."""


class RegistrationError(InputError):
    """A plugin registered an item that breaks the registry's contract."""


# ---------------------------------------------------------------------------
# Plugin manager
# ---------------------------------------------------------------------------

def _split_names(value: str) -> list[str]:
    return [part.strip() for part in value.split(",") if part.strip()]


def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    """Entry points of the ``emsbench`` group by name, first one on ``sys.path`` winning (as pluggy does)."""
    found: dict[str, importlib.metadata.EntryPoint] = {}
    for dist in importlib.metadata.distributions():
        for ep in dist.entry_points:
            if ep.group == PROJECT_NAME:
                found.setdefault(ep.name, ep)
    return found


def _apply_env_filters(pm: pluggy.PluginManager, available: list[str]) -> None:
    """Block entry points per :data:`ENV_DISABLE` and :data:`ENV_ALLOW`; warn about unknown names."""
    known = ", ".join(sorted(available)) or "none"
    for var in (ENV_DISABLE, ENV_ALLOW):
        for name in _split_names(os.environ.get(var, "")):
            if name not in available:
                warnings.warn(PluginWarning(f"{var} names {name!r}, which is not an installed "
                                            f"emsbench plugin; installed: {known}"), stacklevel=3)
    for name in _split_names(os.environ.get(ENV_DISABLE, "")):
        pm.set_blocked(name)
    allowed = os.environ.get(ENV_ALLOW)
    if allowed is not None:
        keep = set(_split_names(allowed))
        for name in available:
            if name not in keep:
                pm.set_blocked(name)


def _plugin_error(pm: pluggy.PluginManager, exc: pluggy.PluginValidationError) -> EmsbenchError:
    name = pm.get_name(exc.plugin) or getattr(exc.plugin, "__name__", repr(exc.plugin))
    hooks = ", ".join(sorted(n for n in dir(hookspecs) if n.startswith("register_")))
    return EmsbenchError(f"broken plugin {name!r}: {exc}; emsbench's hooks are: {hooks}")


def get_plugin_manager() -> pluggy.PluginManager:
    """Build a fresh plugin manager with every selected plugin loaded.

    The order is fixed: add the hook specifications, block plugins per the
    environment variables, load the ``emsbench`` entry points (built-ins
    included), then ``check_pending()`` so a misspelt hook fails here.

    A plugin module whose import fails is skipped with a
    :class:`PluginWarning` naming the entry point and the error, so one
    broken plugin cannot hide the others.

    Returns
    -------
    pluggy.PluginManager

    Raises
    ------
    EmsbenchError
        If a plugin implements a hook that does not exist or with arguments
        its specification does not have.
    """
    pm = pluggy.PluginManager(PROJECT_NAME)
    pm.add_hookspecs(hookspecs)
    eps = _entry_points()
    _apply_env_filters(pm, list(eps))
    for name, ep in eps.items():
        if pm.is_blocked(name):
            continue
        try:
            ep.load()  # import once here so a failure is isolated; pluggy re-uses the module
        except Exception as exc:  # noqa: BLE001 - any error in third-party import code
            warnings.warn(PluginWarning(f"plugin {name!r} ({ep.value}) could not be loaded and is "
                                        f"skipped: {type(exc).__name__}: {exc}"), stacklevel=2)
            pm.set_blocked(name)
    try:
        pm.load_setuptools_entrypoints(PROJECT_NAME)
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        raise _plugin_error(pm, exc) from exc
    return pm


# ---------------------------------------------------------------------------
# Registries
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class PluginInfo:
    """Where a registered item came from.

    Attributes
    ----------
    plugin
        The plugin's name in the manager (its entry-point name).
    distribution, version
        The installed distribution providing it, if known.
    """

    plugin: str
    distribution: str | None = None
    version: str | None = None

    def __str__(self) -> str:
        if not self.distribution:
            return repr(self.plugin)
        version = f" {self.version}" if self.version else ""
        return f"{self.plugin!r} ({self.distribution}{version})"


DIRECT = PluginInfo("(direct)")
"""Origin of items added by calling a registry's ``add`` outside a hook."""


@dataclass(frozen=True)
class Entry(Generic[T]):
    """One registered item: its name, the object, a one-line description and its origin."""

    name: str
    obj: T
    description: str
    origin: PluginInfo

    @property
    def plugin(self) -> str:
        return self.origin.plugin

    @property
    def distribution(self) -> str | None:
        return self.origin.distribution

    @property
    def version(self) -> str | None:
        return self.origin.version


class Registry(Generic[T]):
    """Items keyed on their unique name, each remembering the plugin that added it."""

    kind: ClassVar[str] = "item"
    plural: ClassVar[str] = "items"
    description_key: ClassVar[str] = "description"  # field name in ``emsbench list --json``

    def __init__(self) -> None:
        self._entries: dict[str, Entry[T]] = {}

    def _insert(self, name: str, obj: T, description: str, origin: PluginInfo | None) -> None:
        origin = origin or DIRECT
        if name in self._entries:
            first = self._entries[name].origin
            raise RegistrationError(f"{self.kind} {name!r} is registered by both plugin {first} "
                                    f"and plugin {origin}; uninstall or disable one of them "
                                    f"({ENV_DISABLE}=...)", field=name)
        self._entries[name] = Entry(name, obj, " ".join(str(description or "").split()), origin)

    def _discard(self, origin: PluginInfo) -> None:
        """Forget everything ``origin`` added (used when its hook fails half-way)."""
        self._entries = {k: e for k, e in self._entries.items() if e.origin != origin}

    def entry(self, name: str) -> Entry[T]:
        """The entry registered as `name`.

        Raises
        ------
        InputError
            If `name` is unknown; the message lists the valid names.
        """
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            known = ", ".join(self.names()) or (
                f"none registered (check that emsbench is installed and {ENV_ALLOW} / "
                f"{ENV_DISABLE})")
            raise InputError(f"unknown {self.kind}; known {self.plural}: {known}",
                             field=str(name)) from None

    def get(self, name: str) -> T:
        """The object registered as `name` (see :meth:`entry`)."""
        return self.entry(name).obj

    def names(self) -> list[str]:
        """Registered names, sorted."""
        return sorted(self._entries)

    def entries(self) -> list[Entry[T]]:
        """Registered entries, sorted by name."""
        return [self._entries[n] for n in self.names()]

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.names()})"


def _check_data_name(kind: str, name: object, origin: PluginInfo | None) -> str:
    if not isinstance(name, str) or not _DATA_NAME.match(name):
        raise RegistrationError(f"plugin {origin or DIRECT} registers a {kind} with invalid name "
                                f"{name!r}: need a non-empty string without whitespace, '+' or '*'")
    return name


class StrategyRegistry(Registry[type[Strategy]]):
    """Strategy classes keyed on ``cls.name``."""

    kind, plural, description_key = "strategy", "strategies", "summary"

    def add(self, strategy_class: type[Strategy], /, *, origin: PluginInfo | None = None) -> None:
        """Register a strategy class (see :func:`emsbench.hookspecs.register_strategies`).

        Raises
        ------
        RegistrationError
            If the class is not a :class:`~emsbench.strategy.Strategy` subclass,
            its ``name`` is not lower_snake_case, its ``Options`` is not a
            :class:`~emsbench.strategy.StrategyOptions` subclass, or the name
            is taken (naming both plugins).
        """
        who = f"plugin {origin or DIRECT}"
        if not (inspect.isclass(strategy_class) and issubclass(strategy_class, Strategy)):
            raise RegistrationError(f"{who} registers {strategy_class!r}, which is not a subclass "
                                    "of emsbench.Strategy (register the class, not an instance)")
        name = strategy_class.name
        if not isinstance(name, str) or not _STRATEGY_NAME.match(name):
            raise RegistrationError(f"{who} registers {strategy_class.__qualname__} with name "
                                    f"{name!r}: need a non-empty lower_snake_case name such as "
                                    "'my_strategy'")
        opts = strategy_class.Options
        if not (inspect.isclass(opts) and issubclass(opts, StrategyOptions)):
            raise RegistrationError(f"{who} registers strategy {name!r} whose Options is not a "
                                    "subclass of emsbench.strategy.StrategyOptions", field=name)
        self._insert(name, strategy_class, strategy_class.summary, origin)


class CycleRegistry(Registry["Callable[[], Cycle]"]):
    """Cycle loaders keyed on the cycle name; :meth:`load` builds the cycle."""

    kind, plural = "cycle", "cycles"

    def add(self, name: str, loader: Callable[[], Cycle], description: str = "", *,
            origin: PluginInfo | None = None) -> None:
        """Register a cycle loader (see :func:`emsbench.hookspecs.register_cycles`)."""
        _check_data_name(self.kind, name, origin)
        if not callable(loader):
            raise RegistrationError(f"plugin {origin or DIRECT} registers cycle {name!r} with "
                                    f"loader {loader!r}, which is not callable", field=name)
        self._insert(name, loader, description, origin)

    def load(self, name: str) -> Cycle:
        """Build the cycle registered as `name`.

        Raises
        ------
        InputError
            If `name` is unknown (listing the known cycles) or the loader rejects its data.
        EmsbenchError
            If the plugin's loader fails otherwise or does not return a Cycle.
        """
        from emsbench.cycles import Cycle

        entry = self.entry(name)
        try:
            cycle = entry.obj()
        except EmsbenchError:
            raise
        except Exception as exc:  # noqa: BLE001 - a plugin's loader
            raise EmsbenchError(f"cycle {name!r} of plugin {entry.origin} failed to load: "
                                f"{type(exc).__name__}: {exc}") from exc
        if not isinstance(cycle, Cycle):
            raise EmsbenchError(f"cycle {name!r} of plugin {entry.origin}: loader returned "
                                f"{type(cycle).__name__}, expected emsbench.cycles.Cycle")
        return cycle


class VehicleRegistry(Registry["Path | Callable[[Mapping[str, Any] | None], Vehicle]"]):
    """Vehicle YAML paths or loaders keyed on the vehicle name; :meth:`load` builds the vehicle."""

    kind, plural = "vehicle", "vehicles"

    def add(self, name: str, path_or_loader: str | PathLike | Callable[..., Vehicle],
            description: str = "", *, origin: PluginInfo | None = None) -> None:
        """Register a vehicle file or loader (see :func:`emsbench.hookspecs.register_vehicles`)."""
        _check_data_name(self.kind, name, origin)
        if isinstance(path_or_loader, (str, PathLike)):
            obj: Any = Path(path_or_loader)
        elif callable(path_or_loader):
            obj = path_or_loader
        else:
            raise RegistrationError(f"plugin {origin or DIRECT} registers vehicle {name!r} with "
                                    f"{path_or_loader!r}: need a YAML path or a loader(overrides)",
                                    field=name)
        self._insert(name, obj, description, origin)

    def load(self, name: str, overrides: Mapping[str, Any] | None = None) -> Vehicle:
        """Build the vehicle registered as `name`, applying parameter `overrides`.

        Raises
        ------
        InputError
            If `name` is unknown (listing the known vehicles) or its data are invalid.
        EmsbenchError
            If the plugin's loader fails otherwise or does not return a Vehicle.
        """
        from emsbench.vehicle import Vehicle, load_vehicle

        entry = self.entry(name)
        if isinstance(entry.obj, Path):
            return load_vehicle(entry.obj, overrides=overrides)
        try:
            vehicle = entry.obj(overrides)
        except EmsbenchError:
            raise
        except Exception as exc:  # noqa: BLE001 - a plugin's loader
            raise EmsbenchError(f"vehicle {name!r} of plugin {entry.origin} failed to load: "
                                f"{type(exc).__name__}: {exc}") from exc
        if not isinstance(vehicle, Vehicle):
            raise EmsbenchError(f"vehicle {name!r} of plugin {entry.origin}: loader returned "
                                f"{type(vehicle).__name__}, expected emsbench.vehicle.Vehicle")
        return vehicle


@dataclass(frozen=True)
class Registries:
    """The three registries filled by one plugin manager."""

    strategies: StrategyRegistry
    cycles: CycleRegistry
    vehicles: VehicleRegistry


def _origins(pm: pluggy.PluginManager) -> Callable[[object], PluginInfo]:
    """Map a plugin object to its :class:`PluginInfo` (entry-point name, distribution, version)."""
    read: dict[int, tuple[str, str]] = {}  # a distribution's metadata parsed once, not twice per entry point
    by_plugin = {}
    for plugin, dist in pm.list_plugin_distinfo():
        inner = getattr(dist, "_dist", dist)  # pluggy's facade wraps one importlib.metadata distribution
        if id(inner) not in read:
            meta = inner.metadata
            read[id(inner)] = (meta["name"], meta["version"])  # DistFacade.project_name and .version
        by_plugin[id(plugin)] = read[id(inner)]
    top_level: dict[str, list[str]] | None = None

    def origin(plugin: object) -> PluginInfo:
        nonlocal top_level
        name = pm.get_name(plugin) or repr(plugin)
        if id(plugin) in by_plugin:
            return PluginInfo(name, *by_plugin[id(plugin)])
        module = getattr(plugin, "__name__", None)
        if isinstance(module, str) and sys.modules.get(module) is plugin:
            if top_level is None:
                top_level = importlib.metadata.packages_distributions()
            dists = top_level.get(module.partition(".")[0], [])
            if dists:
                return PluginInfo(name, dists[0], importlib.metadata.version(dists[0]))
        return PluginInfo(name)

    return origin


def load_registries(pm: pluggy.PluginManager | None = None) -> Registries:
    """Ask every plugin of `pm` to register its strategies, cycles and vehicles.

    Each hook implementation is called on its own (in pluggy's call order)
    with a ``register`` bound to its plugin, so every entry records where it
    came from.  A hook that raises is reported as a :class:`PluginWarning`
    and whatever that plugin registered in that hook is dropped; contract
    violations (duplicate names, invalid classes) are errors.

    Parameters
    ----------
    pm
        Plugin manager; a fresh :func:`get_plugin_manager` if ``None``.

    Raises
    ------
    RegistrationError
        For a duplicate name or an item that breaks its registry's contract.
    """
    pm = get_plugin_manager() if pm is None else pm
    regs = Registries(StrategyRegistry(), CycleRegistry(), VehicleRegistry())
    origin_of = _origins(pm)
    for hook_name, registry in (("register_strategies", regs.strategies),
                                ("register_cycles", regs.cycles),
                                ("register_vehicles", regs.vehicles)):
        for impl in reversed(getattr(pm.hook, hook_name).get_hookimpls()):
            if impl.hookwrapper or impl.wrapper:
                continue  # a wrapper around registration has nothing to register itself
            origin = origin_of(impl.plugin)
            kwargs = {"register": functools.partial(registry.add, origin=origin)}
            try:
                impl.function(*(kwargs[arg] for arg in impl.argnames))
            except RegistrationError:
                raise
            except Exception as exc:  # noqa: BLE001 - third-party hook code
                registry._discard(origin)
                warnings.warn(PluginWarning(f"plugin {origin} failed in {hook_name} and its "
                                            f"{registry.plural} are skipped: "
                                            f"{type(exc).__name__}: {exc}"), stacklevel=2)
    return regs


@functools.lru_cache(maxsize=None)
def registries() -> Registries:
    """The process-wide registries, loaded on first use.

    ``registries.cache_clear()`` forgets them, so the next call builds a
    fresh plugin manager (tests do this after changing plugins).
    """
    return load_registries()
