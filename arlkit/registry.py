"""Component discovery and construction.

Built-in components live under ``plugins/`` (imported as ``arlkit_plugins``) and are
found through the ``arlkit`` entry-point group, exactly as third-party plugins are.
``ARLKIT_PLUGINS`` (a comma list of entry-point or distribution names) restricts which
*external* plugins load; set it to the empty string to load only the built-ins; a name in
it that no installed plugin has is reported on stderr.

A plugin that fails in any way while it loads (its import raises anything, even
``SystemExit``; a hook that is not an arlkit hook, such as a misspelled ``register_agentz``;
a hook that raises; a component that is not a decorated attrs class, or whose name is
taken) is reported by name in :attr:`Registry.errors` and skipped; the rest load. Only
``KeyboardInterrupt`` goes through. :func:`build_component` does the same for a
component's ``build()``: a failure, or a result of the wrong type, names the component
and its plugin.
"""

from __future__ import annotations

import contextlib
import difflib
import os
import re
import sys
import warnings
from functools import partial
from importlib import metadata
from typing import Any, Iterable

import attrs
import pluggy

from arlkit import hookspecs
from arlkit.errors import ArlkitError, SpecError, exception_line
from arlkit.params import config_fields
from arlkit.spec import config_from_values, parse_spec

__all__ = ["component", "Component", "Command", "Registry", "get_registry", "reset_registry", "build_component",
           "BUILTIN_DISTRIBUTION"]

BUILTIN_DISTRIBUTION = "arlkit"
KINDS = tuple(hookspecs.HOOK_KINDS.values())

#: The method each kind's config class must have (checked when a plugin registers it).
_BUILD_METHOD = {"environment": "build", "belief": "build", "agent": "build", "expansion": "kernels",
                 "rollout": "kernels", "query-heuristic": "build", "observer": "build"}

_SPEC_SYNTAX = set(":,=;") | {" ", "\t", "\n", "\r"}
_COMMAND_NAME = re.compile(r"[a-z][a-z0-9]*(-[a-z0-9]+)*")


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
        from arlkit.spec import default_text

        return [(a.name, default_text(a), a.metadata["constraint"], a.metadata["help"])
                for a in config_fields(self.config)]


@attrs.frozen
class Command:
    """A subcommand registered through the ``register_commands`` hook: ``add_arguments(parser)``
    adds its flags, ``handler(args)`` runs it (see :func:`arlkit.hookspecs.register_commands`)."""

    name: str
    add_arguments: Any
    handler: Any
    help: str
    plugin: str


class Registry:
    """Every registered component, by kind and name."""

    def __init__(self):
        self._by_kind: dict[str, dict[str, Component]] = {k: {} for k in KINDS}
        self._commands: dict[str, Command] = {}
        self.errors: list[tuple[str, str]] = []  # (plugin name, one-line reason)
        self.warnings: list[str] = []  # one line each, e.g. an ARLKIT_PLUGINS name nothing has
        self.plugins: list[tuple[str, str]] = []  # (plugin name, distribution)
        self._pm = pluggy.PluginManager("arlkit")
        self._pm.add_hookspecs(hookspecs)

    # --- loading -------------------------------------------------------------------------
    def add_plugin(self, plugin: Any, name: str, distribution: str = "") -> bool:
        """Register a plugin object (usually a module) and collect its components. A plugin
        that fails is reported by name and leaves nothing registered (all its components, or
        none)."""
        try:
            self._pm.register(plugin, name=name)
        except KeyboardInterrupt:
            raise
        except BaseException as err:  # a malformed hookimpl must not stop other plugins
            self._report(name, err)
            return False
        unknown = self._unknown_hooks(name)
        if unknown:
            self._pm.unregister(name=name)
            self._report(name, pluggy.PluginValidationError(plugin, unknown))
            return False
        pending: dict[tuple[str, str], Component] = {}
        commands: dict[str, Command] = {}
        hooks = [(hook_name, partial(self._register, kind=kind, plugin=name, pending=pending))
                 for hook_name, kind in hookspecs.HOOK_KINDS.items()]
        hooks.append((hookspecs.COMMAND_HOOK, partial(self._register_command, plugin=name, pending=commands)))
        for hook_name, register in hooks:
            for impl in getattr(self._pm.hook, hook_name).get_hookimpls():
                if impl.plugin_name != name:
                    continue
                try:
                    impl.function(register=register)
                except KeyboardInterrupt:
                    raise
                except BaseException as err:
                    self._pm.unregister(name=name)
                    self._report(name, err)
                    return False
        for (kind, cname), comp in pending.items():
            self._by_kind[kind][cname] = comp
        self._commands.update(commands)
        self.plugins.append((name, distribution))
        if not pending and not commands and not self._pm.get_hookcallers(plugin):
            # pluggy ignores a plain function named like a hook: the plugin loads and does nothing,
            # and its components would only be missed later, as "unknown selection".
            self.warnings.append(f"plugin {name!r} registered no components: are its hooks decorated with "
                                 "@hookimpl?")
        return True

    def plugin_versions(self) -> list[tuple[str, str, str]]:
        """``(plugin name, distribution, version)`` of every loaded plugin, in load order (version
        ``""`` when the distribution is unknown, as for a plugin added from Python)."""
        out = []
        for name, dist in self.plugins:
            try:
                version = metadata.version(dist) if dist else ""
            except metadata.PackageNotFoundError:
                version = ""
            out.append((name, dist, version))
        return out

    def _unknown_hooks(self, name: str) -> str:
        """Why ``name`` implements a hook arlkit does not have (pluggy's ``check_pending``
        finds it; we name the hook and the nearest real one), or ``""``."""
        try:
            self._pm.check_pending()
            return ""
        except pluggy.PluginValidationError:
            pass
        known = sorted(n for n, caller in vars(self._pm.hook).items()
                       if not n.startswith("_") and getattr(caller, "spec", None) is not None)
        bad = sorted(n for n, caller in vars(self._pm.hook).items()
                     if not n.startswith("_") and getattr(caller, "spec", None) is None
                     and any(impl.plugin_name == name for impl in caller.get_hookimpls()))
        texts = []
        for hook in bad:
            near = difflib.get_close_matches(hook, known, n=1)
            texts.append(f"{hook!r}" + (f" (did you mean {near[0]!r}?)" if near else ""))
        return f"unknown hook {', '.join(texts)}; arlkit's hooks: {', '.join(known)}"

    def _report(self, name: str, err: BaseException):
        reason = exception_line(err)
        self.errors.append((name, reason))
        warnings.warn(f"arlkit plugin {name!r} failed to load and was skipped: {reason}", stacklevel=3)

    def _register(self, config_cls, *, kind: str, plugin: str, pending: dict):
        if not isinstance(config_cls, type):
            raise TypeError(f"register() takes a config class, got {type(config_cls).__name__} {config_cls!r:.60}")
        ckind = getattr(config_cls, "component_kind", None)
        cname = getattr(config_cls, "component_name", None)
        if ckind is None or cname is None:
            raise TypeError(f"{config_cls!r} is not decorated with @arlkit.component(kind, name)")
        if ckind != kind:
            raise TypeError(f"{cname!r} is a {ckind} but was registered through the {kind} hook")
        if not isinstance(cname, str) or not cname or set(cname) & _SPEC_SYNTAX:
            raise TypeError(f"component name {cname!r} cannot be written in a spec (no spaces, ':', ',', '=' or ';')")
        table = self._by_kind[kind]
        if cname in table:
            raise ValueError(f"{kind} {cname!r} is already registered by plugin {table[cname].plugin!r}")
        if (kind, cname) in pending:
            raise ValueError(f"{kind} {cname!r} is registered twice")
        if not attrs.has(config_cls):
            raise TypeError(f"{kind} {cname!r}: {config_cls.__name__} is not an attrs class (decorate it with "
                            "@attrs.frozen and declare its fields with arlkit.param)")
        for a in attrs.fields(config_cls):
            if a.init and a.default is attrs.NOTHING and "help" not in a.metadata:
                raise TypeError(f"{kind} {cname!r}: field {a.name!r} has no default and is not an arlkit.param(), "
                                "so no spec could set it")
        method = _BUILD_METHOD.get(kind)
        if method is not None and not callable(getattr(config_cls, method, None)):
            raise TypeError(f"{kind} {cname!r}: {config_cls.__name__} has no {method}() method")
        comp = Component(kind, cname, config_cls, plugin)
        comp.parameters()  # `arlkit plugins` must be able to list it (a broken default fails here)
        self._refuse_shadowing(comp, pending)
        pending[(kind, cname)] = comp

    def _refuse_shadowing(self, comp: Component, pending: dict):
        """Refuse a part whose key is also a key of an agent that takes parts of its kind
        (``sims``, ``depth``, ...): a flat ``sims=`` could not say which it sets, and the
        part's own could never be set with the agent's name taken first."""
        agents = list(self._by_kind["agent"].values()) + [c for (k, _), c in pending.items() if k == "agent"]
        keys = {a.name for a in config_fields(comp.config)}
        for agent in agents:
            slots = [slot for slot in getattr(agent.config, "part_slots", ()) if slot.kind == comp.kind]
            clash = sorted(keys & {a.name for a in config_fields(agent.config)})
            if slots and clash:
                raise TypeError(f"{comp.kind} {comp.name!r}: its key {clash[0]!r} is also a key of agent "
                                f"{agent.name!r} (plugin {agent.plugin!r}), which takes {comp.kind} parts: rename "
                                "it (a part's keys must not shadow its planner's)")

    def _register_command(self, name, add_arguments, handler, help="", *, plugin: str, pending: dict):
        if not isinstance(name, str) or not _COMMAND_NAME.fullmatch(name):
            raise TypeError(f"command name {name!r} must be lower-case words joined by '-', such as 'my-report'")
        if name in self._commands:
            raise ValueError(f"command {name!r} is already registered by plugin {self._commands[name].plugin!r}")
        if name in pending:
            raise ValueError(f"command {name!r} is registered twice")
        for what, fn in (("add_arguments", add_arguments), ("handler", handler)):
            if not callable(fn):
                raise TypeError(f"command {name!r}: {what} must be callable, got {type(fn).__name__}")
        if not isinstance(help, str):
            raise TypeError(f"command {name!r}: help must be a string, got {type(help).__name__}")
        pending[name] = Command(name, add_arguments, handler, " ".join(help.split()), plugin)

    def load_entry_points(self, allowed: Iterable[str] | None = None):
        allowed_set = None if allowed is None else {a.strip() for a in allowed if a.strip()}
        seen = set()
        matched: set[str] = set()
        external: dict[str, str] = {}  # external entry-point name -> distribution, for messages
        loaded_from: dict[str, str] = {}  # plugin name -> the distribution that took it

        # Built-ins first, so that a third-party component cannot displace a built-in one;
        # then by name and distribution, so that which of two clashing plugins loads never
        # depends on the order of sys.path.
        def order(e):
            return (e.dist is None or e.dist.name != BUILTIN_DISTRIBUTION, e.name,
                    e.dist.name if e.dist is not None else "")

        for ep in sorted(metadata.entry_points(group="arlkit"), key=order):
            dist = ep.dist.name if ep.dist is not None else ""
            key = (dist, ep.name, ep.value)
            if key in seen:
                continue
            seen.add(key)
            builtin = dist == BUILTIN_DISTRIBUTION
            if not builtin:
                external.setdefault(ep.name, dist)
            if not builtin and allowed_set is not None:
                hits = {ep.name, dist} & allowed_set
                if not hits:
                    continue
                matched |= hits
            name = ep.name
            if name in loaded_from:
                # Same entry-point name as a plugin already loaded: name both distributions, or
                # the error would read as if the plugin that did load had failed.
                self._report(f"{name} (from {dist or 'an unknown distribution'})",
                             ValueError(f"the plugin name {name!r} is already taken by the distribution "
                                        f"{loaded_from[name] or '(unknown)'!r}; rename one of the entry points"))
                continue
            loaded_from[name] = dist
            try:
                module = ep.load()
            except KeyboardInterrupt:
                raise
            except BaseException as err:  # SystemExit too: one bad plugin must not end the command
                self._report(name, err)
                continue
            self.add_plugin(module, name=name, distribution=dist)
        if allowed_set:
            missing = sorted(allowed_set - matched)
            if missing:
                have = ", ".join(f"{n} ({d})" if d and d != n else n for n, d in sorted(external.items()))
                self.warnings.append(f"ARLKIT_PLUGINS names {', '.join(map(repr, missing))}, which no installed "
                                     f"plugin has; installed external plugins: {have or '(none)'}")

    # --- lookup --------------------------------------------------------------------------
    def commands(self) -> dict[str, Command]:
        """Every registered subcommand by name, built-ins first, in registration order."""
        return dict(self._commands)

    def components(self, kind: str) -> dict[str, Component]:
        return dict(self._by_kind[kind])

    def get(self, kind: str, name: str) -> Component:
        table = self._by_kind[kind]
        if name not in table:
            known = ", ".join(sorted(table)) or "(none registered)"
            raise SpecError(f"unknown {kind} {name!r}; known {kind}s: {known}")
        return table[name]

    def part_slot_keys(self, comp: Component) -> list[str]:
        """The slot keys under which an agent can choose ``comp`` as a part (``["selection"]``,
        a reward belief ``["rewards"]``): the prefixes of its qualified keys (``selection.u``)."""
        keys = set()
        for agent in self._by_kind["agent"].values():
            for slot in getattr(agent.config, "part_slots", ()):
                if slot.kind == comp.kind and getattr(comp.config, "target", slot.key) == slot.key:
                    keys.add(slot.key)
        return sorted(keys)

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
        # A plugin's print at import goes to stderr: stdout is for results (``--json``).
        with warnings.catch_warnings(), contextlib.redirect_stdout(sys.stderr):
            warnings.simplefilter("ignore")
            reg.load_entry_points(allowed)
        for name, reason in reg.errors:
            print(f"arlkit: plugin {name!r} failed to load and was skipped: {reason}", file=sys.stderr)
        for line in reg.warnings:
            print(f"arlkit: warning: {line}", file=sys.stderr)
        _REGISTRY = reg
    return _REGISTRY


def reset_registry():
    """Forget the process-wide registry (tests use this after changing plugins)."""
    global _REGISTRY
    _REGISTRY = None


#: What each kind's ``build()`` must return, by the methods the caller uses.
_BUILT_METHODS = {"environment": ("task", "step", "with_horizon"), "agent": ("act", "action_info", "observe", "summary"),
                  "observer": ("on_run_start", "on_decision", "on_step", "on_run_end"),
                  "query-heuristic": ("start_step", "query", "explore_actions", "observe")}


def build_component(config, *args, registry: Registry | None = None, method: str = "build", **kwargs):
    """``config.build(*args, **kwargs)`` (or another ``method``: a planner part's
    ``kernels``), so that a plugin's failure is one line naming it.

    An :class:`~arlkit.errors.ArlkitError` (a component refusing its input on purpose)
    passes through; any other exception, and a result that lacks what the caller needs
    (``None``, say), becomes an :class:`ArlkitError` naming the component and its plugin.
    """
    kind = getattr(type(config), "component_kind", None) or "component"
    name = getattr(type(config), "component_name", None) or type(config).__name__
    plugin = None
    if kind in KINDS:
        reg = registry or get_registry()
        comp = reg.components(kind).get(name)
        plugin = comp.plugin if comp is not None and comp.config is type(config) else None
    who = f"{kind} {name!r}" + (f" (plugin {plugin!r})" if plugin else "")
    try:
        built = getattr(config, method)(*args, **kwargs)
    except (ArlkitError, KeyboardInterrupt):
        raise
    except BaseException as err:
        raise ArlkitError(f"{who} failed to {'build' if method == 'build' else f'give its {method}'}: "
                          f"{exception_line(err)}") from err
    missing = [m for m in _BUILT_METHODS.get(kind, ()) if not callable(getattr(built, m, None))]
    if built is None or missing:
        what = "None" if built is None else (f"a {type(built).__name__!r}, which lacks "
                                             + ", ".join(f"{m}()" for m in missing))
        raise ArlkitError(f"{who}: {method}() returned {what}")
    if kind == "observer":
        from arlkit.observers import label_observer

        label_observer(built, who)
    return built
