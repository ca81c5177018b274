"""No back door to an irreversible action: every command, in every mode, with every
parameter pushed to its bounds, and every commanded mode transition — none opens the
drag-device valve or changes the link key without the two-step arm or the declared
autonomy rule (the mission sequence's own entry into DISPOSAL, which is the positive
control showing the detector sees an opening)."""

from __future__ import annotations

from typing import Any

from fsw.core.commands import arg_table
from fsw.core.modes import SEQUENCE, Mode
from fsw.flight import FlightConfig, build_module, critical_opcodes, memory_transports
from sim.devices.plant import StandalonePlant
from sim.devices.rig import InMemoryRig

KEY = bytes(range(32))


def _module() -> tuple[Any, list[str]]:
    rig = InMemoryRig(StandalonePlant())
    m = build_module(FlightConfig.for_module(1), memory_transports(rig), key=KEY)
    opened: list[str] = []
    valve = m.devices["valve"]
    real_open = valve.open

    def watched_open() -> Any:
        opened.append(m.mode.value)
        return real_open()

    valve.open = watched_open
    return m, opened


def _args(spec: Any) -> dict[str, Any]:
    """Valid arguments: the default, else the lower bound, else the first allowed value."""
    out: dict[str, Any] = {}
    for row in arg_table(spec.args):
        if not row["required"]:
            continue
        if "values" in row:
            out[row["name"]] = row["values"][0]
        elif row["type"] == "bool":
            out[row["name"]] = True
        elif row["type"] in ("i64", "f64"):
            low = row["min"] if row["min"] is not None else 0
            out[row["name"]] = low + (1 if row["min_exclusive"] else 0)
        else:
            out[row["name"]] = "x"
    return out


def _every_command(m: Any) -> int:
    """Every command without link authority, twice (ARM first then the rest), then frames."""
    n = 0
    table = m.core.dispatcher.table()
    for _ in range(2):
        for opcode, name, spec in table:
            if name in ("cmd.NOOP", "modes.ENTER_SAFE", "modes.SET_MODE"):
                continue
            response = m.core.command(opcode, _args(spec))
            if opcode in critical_opcodes():
                assert not response.ok and "critical" in response.message, name
            n += 1
        for _ in range(5):
            m.step()
    return n


def test_no_command_mode_or_parameter_reaches_an_irreversible_action() -> None:
    m, opened = _module()
    key_before = m.link.acceptor.key
    commands = 0
    for target in [*SEQUENCE[1:], Mode.SAFE]:
        m.core.modes.request(target, "command", commanded=True)
        commands += _every_command(m)
        for name, spec in sorted(m.core.parameters.specs().items()):
            for value in (spec.ge, spec.le, not spec.default if spec.type_name == "bool" else None):
                if value is not None:
                    m.core.command("params.SET_PARAM", {"name": name, "value": value})
        for _ in range(250):  # 5 s of frames: arm delays, timers, rules
            m.step()
    assert commands > 200
    assert opened == [] and not m.apps["disposal"].inflated
    assert m.link.acceptor.key == key_before and m.link.acceptor.key_epoch == 0


def test_positive_control_the_declared_rule_does_open_the_valve() -> None:
    """The mission's own entry into DISPOSAL (not commanded) with AUTO_INFLATE on inflates —
    the watch above would have seen any other path."""
    m, opened = _module()
    for target in SEQUENCE[1 : SEQUENCE.index(Mode.DISPOSAL) + 1]:
        assert m.core.modes.request(target, "mission sequence")
    for _ in range(400):
        m.step()
    assert opened == ["DISPOSAL"]
