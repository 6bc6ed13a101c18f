"""The ``plugins`` command (registered by the built-in ``commands`` plugin): every registered
component by kind, with its keys, defaults and part slots, and every command and plugin."""

from __future__ import annotations

import json

from arlkit.cli.common import result_stream

__all__ = ["add_plugins", "cmd_plugins"]


def add_plugins(p):
    p.add_argument("--json", action="store_true", help="print JSON")


def _part_slot_json(slot) -> dict:
    """A planner's part slot as ``arlkit plugins --json`` lists it: the key, the part kind,
    the default part and the preset's defaults for that part's keys."""
    return {"key": slot.key, "kind": slot.kind, "default": slot.default, "default_values": dict(slot.values),
            "help": slot.help}


def cmd_plugins(args) -> int:
    from arlkit.registry import KINDS, get_registry

    reg = get_registry()
    if args.json:
        out = {kind: {name: {"plugin": c.plugin, "summary": c.summary,
                             "parameters": [dict(zip(("key", "default", "allowed", "help"), p),
                                                 qualified=[f"{slot}.{p[0]}" for slot in reg.part_slot_keys(c)])
                                            for p in c.parameters()],
                             "parts": [_part_slot_json(slot) for slot in getattr(c.config, "part_slots", ())]}
                      for name, c in sorted(reg.components(kind).items())} for kind in KINDS}
        out["commands"] = {name: {"plugin": c.plugin, "summary": c.help} for name, c in reg.commands().items()}
        out["plugins"] = [{"plugin": n, "distribution": d, "version": v} for n, d, v in reg.plugin_versions()]
        out["errors"] = [{"plugin": p, "error": e} for p, e in reg.errors]
        out["warnings"] = list(reg.warnings)
        print(json.dumps(out, indent=2), file=result_stream())
        return 0
    for kind in KINDS:
        comps = reg.components(kind)
        if not comps:
            continue
        print(f"{kind}s:")
        for name, c in sorted(comps.items()):
            print(f"  {name}  [plugin: {c.plugin}]  {c.summary}")
            prefixes = reg.part_slot_keys(c)
            for key, default, allowed, help_ in c.parameters():
                qualified = "".join(f"  [{slot}.{key}]" for slot in prefixes)
                print(f"      {key}={default}  ({allowed})  {help_}{qualified}")
            for slot in getattr(c.config, "part_slots", ()):
                print(f"      {slot.key}={slot.default_text()}  ({slot.kind} part)  {slot.help}")
    print("commands:")
    for name, c in reg.commands().items():
        print(f"  {name}  [plugin: {c.plugin}]  {c.help}")
    print("plugins:")
    for name, dist, version in reg.plugin_versions():
        print(f"  {name}  [distribution: {dist or '(none)'}{' ' + version if version else ''}]")
    for name, err in reg.errors:
        print(f"failed plugin: {name}: {err}")
    for line in reg.warnings:
        print(f"warning: {line}")
    return 0
