"""Component discovery and construction.

Built-in components live under ``plugins/`` (imported as ``arlkit_plugins``) and are
found through the ``arlkit`` entry-point group, exactly as third-party plugins are.
``ARLKIT_PLUGINS`` (a comma list of entry-point or distribution names) restricts which
*external* plugins load; set it to the empty string to load only the built-ins. A plugin
that fails to import or to register is reported by name in :attr:`Registry.errors` and
skipped; the rest load.
"""

from __future__ import annotations

import os
import sys
import warnings
from functools import partial
from importlib import metadata
from typing import Any, Iterable

import attrs
import pluggy

from arlkit import hookspecs
from arlkit.errors import SpecError
from arlkit.params import config_fields
from arlkit.spec import config_from_values, parse_spec

__all__ = ["component", "Component", "Registry", "get_registry", "reset_registry", "BUILTIN_DISTRIBUTION"]

BUILTIN_DISTRIBUTION = "arlkit"
KINDS = tuple(hookspecs.HOOK_KINDS.values())


def component(kind: str, name: str):
    """Class decorator: mark an attrs config class as a component of ``kind`` named ``name``."""
    if kind not in KINDS:
        raise ValueError(f"unknown component kind {kind!r}; kinds: {', '.join(KINDS)}")

    def mark(cls):
        cls.component_kind = kind
        cls.component_name = name
        return cls

    return mark


@attrs.frozen
class Component:
    kind: str
    name: str
    config: type
    plugin: str

    @property
    def summary(self) -> str:
        doc = (self.config.__doc__ or "").strip()
        return " ".join(doc.split("\n\n")[0].split())  # the first paragraph, on one line

    def parameters(self) -> list[tuple[str, str, str, str]]:
        """``(key, default, allowed, help)`` for every field."""
        from arlkit.spec import _default_text

        return [(a.name, _default_text(a), a.metadata["constraint"], a.metadata["help"])
                for a in config_fields(self.config)]


class Registry:
    """Every registered component, by kind and name."""

    def __init__(self):
        self._by_kind: dict[str, dict[str, Component]] = {k: {} for k in KINDS}
        self.errors: list[tuple[str, str]] = []  # (plugin name, one-line reason)
        self.plugins: list[tuple[str, str]] = []  # (plugin name, distribution)
        self._pm = pluggy.PluginManager("arlkit")
        self._pm.add_hookspecs(hookspecs)

    # --- loading -------------------------------------------------------------------------
    def add_plugin(self, plugin: Any, name: str, distribution: str = "") -> bool:
        """Register a plugin object (usually a module) and collect its components."""
        try:
            self._pm.register(plugin, name=name)
        except Exception as err:  # a malformed hookimpl must not stop other plugins
            self._report(name, err)
            return False
        self.plugins.append((name, distribution))
        for hook_name, kind in hookspecs.HOOK_KINDS.items():
            for impl in getattr(self._pm.hook, hook_name).get_hookimpls():
                if impl.plugin_name != name:
                    continue
                try:
                    impl.function(register=partial(self._register, kind=kind, plugin=name))
                except Exception as err:
                    self._report(name, err)
        return True

    def _report(self, name: str, err: BaseException):
        reason = f"{type(err).__name__}: {err}".splitlines()[0]
        self.errors.append((name, reason))
        warnings.warn(f"arlkit plugin {name!r} failed to load and was skipped: {reason}", stacklevel=3)

    def _register(self, config_cls, *, kind: str, plugin: str):
        ckind = getattr(config_cls, "component_kind", None)
        cname = getattr(config_cls, "component_name", None)
        if ckind is None or cname is None:
            raise TypeError(f"{config_cls!r} is not decorated with @arlkit.component(kind, name)")
        if ckind != kind:
            raise TypeError(f"{cname!r} is a {ckind} but was registered through the {kind} hook")
        table = self._by_kind[kind]
        if cname in table:
            raise ValueError(f"{kind} {cname!r} is already registered by plugin {table[cname].plugin!r}")
        table[cname] = Component(kind, cname, config_cls, plugin)

    def load_entry_points(self, allowed: Iterable[str] | None = None):
        allowed_set = None if allowed is None else {a.strip() for a in allowed if a.strip()}
        seen = set()
        # Built-ins first, so that a third-party component cannot displace a built-in one.
        def order(e):
            return (e.dist is None or e.dist.name != BUILTIN_DISTRIBUTION, e.name)

        for ep in sorted(metadata.entry_points(group="arlkit"), key=order):
            dist = ep.dist.name if ep.dist is not None else ""
            key = (ep.name, ep.value)
            if key in seen:
                continue
            seen.add(key)
            builtin = dist == BUILTIN_DISTRIBUTION
            if not builtin and allowed_set is not None and not ({ep.name, dist} & allowed_set):
                continue
            name = ep.name
            if not builtin and any(n == name for n, _ in self.plugins):
                # Same entry-point name as a plugin already loaded: name the distribution too,
                # or the error would read as if the built-in had failed.
                self._report(f"{name} (from {dist or 'an unknown distribution'})",
                             ValueError(f"the plugin name {name!r} is already taken; rename the entry point"))
                continue
            try:
                module = ep.load()
            except Exception as err:
                self._report(name, err)
                continue
            self.add_plugin(module, name=name, distribution=dist)

    # --- lookup --------------------------------------------------------------------------
    def components(self, kind: str) -> dict[str, Component]:
        return dict(self._by_kind[kind])

    def get(self, kind: str, name: str) -> Component:
        table = self._by_kind[kind]
        if name not in table:
            known = ", ".join(sorted(table)) or "(none registered)"
            raise SpecError(f"unknown {kind} {name!r}; known {kind}s: {known}")
        return table[name]

    def config(self, kind: str, spec: str):
        """Parse ``spec`` and build the validated config of the component it names."""
        name, values = parse_spec(spec, what=kind)
        comp = self.get(kind, name)
        from_spec = getattr(comp.config, "from_spec_values", None)
        if from_spec is not None:
            return from_spec(values, self)
        return config_from_values(comp.config, values, owner=name)


_REGISTRY: Registry | None = None


def get_registry() -> Registry:
    """The process-wide registry: built-ins plus the external plugins ``ARLKIT_PLUGINS`` allows."""
    global _REGISTRY
    if _REGISTRY is None:
        env = os.environ.get("ARLKIT_PLUGINS")
        allowed = None if env is None else env.split(",")
        reg = Registry()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            reg.load_entry_points(allowed)
        for name, reason in reg.errors:
            print(f"arlkit: plugin {name!r} failed to load and was skipped: {reason}", file=sys.stderr)
        _REGISTRY = reg
    return _REGISTRY


def reset_registry():
    """Forget the process-wide registry (tests use this after changing plugins)."""
    global _REGISTRY
    _REGISTRY = None
