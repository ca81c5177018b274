"""The flight dictionary: every command, telemetry channel, event and parameter.

Built from component *declarations* (classes, or instances with their own name/id), so
the ground can get it without starting any flight code: ``bolas fsw dictionary --json``.
Ids are the declared ``component id * 256 + local id``; the dictionary carries a CRC-32
of its own canonical JSON so both ends can check they agree. ``housekeeping`` lists each
component's PUS-3 structure (SID, parameters in order, wire types) and every event its
parameters' wire types (``arg_types``), as :mod:`fsw.core.housekeeping` sends them.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any

from fsw.core.commands import arg_table
from fsw.core.component import Component, global_id
from fsw.core.housekeeping import WIRE_TYPE, event_arg_types, structure_id, structure_layout
from fsw.core.parameters import crc32

#: component ids 0x01..0x0F are reserved for the core; apps use 0x10..0xFF
CORE_ID_MAX = 0x0F


def _limits(spec: Any) -> dict[str, float | None] | None:
    lim = spec.limits
    if lim is None:
        return None
    return {
        "red_low": lim.red_low,
        "yellow_low": lim.yellow_low,
        "yellow_high": lim.yellow_high,
        "red_high": lim.red_high,
    }


class Dictionary:
    """The declarations of a set of components, checked for unique names and ids."""

    def __init__(self, components: Iterable[type[Component] | Component] = ()) -> None:
        self._entries: list[tuple[str, int, type[Component]]] = []
        for c in components:
            self.add(c)

    def add(self, component: type[Component] | Component) -> None:
        """Add a component class (its NAME and ID) or instance (its name and id)."""
        if isinstance(component, Component):
            name, cid, cls = component.name, component.component_id, type(component)
        else:
            name, cid, cls = component.NAME, component.ID, component
        if not name or not 1 <= cid <= 255:
            raise ValueError(f"component {cls.__name__}: NAME {name!r} / ID {cid!r} invalid")
        for other, other_id, _ in self._entries:
            if other == name:
                raise ValueError(f"component name {name!r} is used twice")
            if other_id == cid:
                raise ValueError(f"component id 0x{cid:02x} of {name!r} is already {other!r}")
        self._entries.append((name, cid, cls))

    def export(self) -> dict[str, Any]:
        """Plain-data dictionary: components, commands, telemetry, events, parameters."""
        comps: list[dict[str, Any]] = []
        cmds: list[dict[str, Any]] = []
        tlm: list[dict[str, Any]] = []
        evts: list[dict[str, Any]] = []
        prms: list[dict[str, Any]] = []
        autonomy: list[dict[str, Any]] = []
        hk: list[dict[str, Any]] = []
        for name, cid, cls in sorted(self._entries, key=lambda e: e[1]):
            layout = structure_layout(cls.TELEMETRY)
            if layout:
                hk.append(
                    {
                        "sid": structure_id(cid),
                        "component": name,
                        "parameters": [f"{name}.{attr}" for attr, _ in layout],
                        "types": [WIRE_TYPE[spec.type] for _, spec in layout],
                    }
                )
            comps.append({"name": name, "id": cid, "description": cls.DESCRIPTION})
            for cspec in cls.COMMANDS.values():
                cmds.append(
                    {
                        "opcode": global_id(cid, cspec.local_id),
                        "name": f"{name}.{cspec.name}",
                        "component": name,
                        "description": cspec.description,
                        "critical": cspec.critical,
                        "irreversible": cspec.irreversible,
                        "args": arg_table(cspec.args),
                    }
                )
            for rule_name, rule in getattr(cls, "AUTONOMY", {}).items():
                autonomy.append(
                    {
                        "name": f"{name}.{rule_name}",
                        "component": name,
                        "commands": list(rule.commands),
                        "enable_command": rule.enable_command,
                        "description": rule.description,
                    }
                )
            for attr, tspec in cls.TELEMETRY.items():
                tlm.append(
                    {
                        "id": global_id(cid, tspec.local_id),
                        "name": f"{name}.{attr}",
                        "component": name,
                        "type": tspec.type.value,
                        "wire_type": WIRE_TYPE[tspec.type],
                        "units": tspec.units,
                        "limits": _limits(tspec),
                        "description": tspec.description,
                    }
                )
            for attr, espec in cls.EVENTS.items():
                evts.append(
                    {
                        "id": global_id(cid, espec.local_id),
                        "name": f"{name}.{attr}",
                        "component": name,
                        "severity": espec.severity.name,
                        "format": espec.format,
                        "fields": list(espec.fields),
                        "arg_types": list(event_arg_types(espec.format)),
                        "description": espec.description,
                    }
                )
            for attr, pspec in cls.PARAMETERS.items():
                prms.append(
                    {
                        "id": global_id(cid, pspec.local_id),
                        "name": f"{name}.{attr}",
                        "component": name,
                        "type": pspec.type_name,
                        "default": pspec.default,
                        "min": pspec.ge,
                        "max": pspec.le,
                        "units": pspec.units,
                        "description": pspec.description,
                    }
                )
        body = {
            "components": comps,
            "commands": sorted(cmds, key=lambda c: c["opcode"]),
            "telemetry": sorted(tlm, key=lambda c: c["id"]),
            "events": sorted(evts, key=lambda c: c["id"]),
            "parameters": sorted(prms, key=lambda c: c["id"]),
            "autonomy": sorted(autonomy, key=lambda c: c["name"]),
            "housekeeping": hk,
        }
        canonical = json.dumps(body, sort_keys=True, separators=(",", ":"), default=str)
        return {"format": 1, "crc32": f"0x{crc32(canonical.encode()):08x}", **body}
