"""No back door to an irreversible action: every command, in every mode, with every
parameter pushed to its bounds, and every commanded mode transition — none opens the
drag-device valve, releases the (latched) gripper or changes the link key without the
two-step arm or a declared autonomy rule that is on. Positive controls show the watches
see an opening: the mission sequence's own entry into DISPOSAL (AUTO_INFLATE) and an armed
release from the link. The crawl app's steps in MAPPING (pads moved in turn, hold kept)
are recorded apart: they happen in the walk, and none is a release.

The gripper has exactly one ground path to a release, ``capture.RELEASE_GRIPPER``
(critical, irreversible); the driver's ``release`` is watched for any other."""

from __future__ import annotations

from typing import Any

from fsw.core.commands import arg_table
from fsw.core.modes import SEQUENCE, Mode
from fsw.flight import FlightConfig, build_module, critical_opcodes, memory_transports
from fsw.flight.module import components
from hal.gripper import GripperTelemetry
from hal.health import CommandResult
from sim.devices.plant import StandalonePlant
from sim.devices.rig import InMemoryRig

KEY = bytes(range(32))


class WatchedGripper:
    """A gripper that is latched and records every engage and release (mode at the call)."""

    def __init__(self, module: Any) -> None:
        self.module = module
        self.released: list[str] = []
        self.steps: list[tuple[float, float]] = []
        self.latched = True

    def engage(self) -> CommandResult:
        self.latched = True
        return CommandResult(True, 0.0)

    def release(self) -> CommandResult:
        self.released.append(self.module.mode.value)
        self.latched = False
        return CommandResult(True, 0.0)

    def step(self, turn_rad: float, length_m: float) -> CommandResult:
        self.steps.append((turn_rad, length_m))
        return CommandResult(True, 0.0)

    def read_telemetry(self) -> GripperTelemetry:
        return GripperTelemetry(
            t_s=0.0, contact=True, latched=self.latched, engaged_fraction=float(self.latched)
        )


def _module() -> tuple[Any, list[str], WatchedGripper]:
    rig = InMemoryRig(StandalonePlant())
    m = build_module(FlightConfig.for_module(1), memory_transports(rig), key=KEY)
    opened: list[str] = []
    valve = m.devices["valve"]
    real_open = valve.open

    def watched_open() -> Any:
        opened.append(m.mode.value)
        return real_open()

    valve.open = watched_open
    gripper = WatchedGripper(m)
    m.apps["capture"].gripper = gripper
    m.apps["crawl"].gripper = gripper
    return m, opened, gripper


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


def test_the_dictionary_marks_the_irreversible_commands_and_each_is_critical() -> None:
    """Inflate, gripper release and re-key are irreversible; every irreversible command is
    critical (the link takes it only after an arm); the release rule is declared."""
    specs = {f"{c.NAME}.{s.name}": s for c in components() for s in c.COMMANDS.values()}
    irreversible = {n for n, s in specs.items() if s.irreversible}
    assert {"disposal.INFLATE", "capture.RELEASE_GRIPPER", "comms.REKEY"} <= irreversible
    assert all(specs[n].critical for n in irreversible)
    m, _, _ = _module()
    exported = {c["name"]: c for c in m.core.dictionary()["commands"]}
    assert exported["capture.RELEASE_GRIPPER"]["irreversible"] is True
    assert exported["capture.RELEASE_GRIPPER"]["critical"] is True
    rules = {r["name"]: r for r in m.core.dictionary()["autonomy"]}
    assert all("capture.RELEASE_GRIPPER" not in r["commands"] for r in rules.values())


def test_no_command_mode_or_parameter_reaches_an_irreversible_action() -> None:
    m, opened, gripper = _module()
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
    assert gripper.released == []
    assert m.link.acceptor.key == key_before and m.link.acceptor.key_epoch == 0


def test_positive_control_the_declared_rule_does_open_the_valve() -> None:
    """The mission's own entry into DISPOSAL (not commanded) with AUTO_INFLATE on inflates —
    the watch above would have seen any other path."""
    m, opened, _ = _module()
    for target in SEQUENCE[1 : SEQUENCE.index(Mode.DISPOSAL) + 1]:
        assert m.core.modes.request(target, "mission sequence")
    for _ in range(400):
        m.step()
    assert opened == ["DISPOSAL"]


def test_the_crawl_steps_in_mapping_and_never_releases() -> None:
    """The crawl app's steps (pads in turn, hold kept) reach the watched gripper in MAPPING
    — the watch sees the crawl — and none of them is a release."""
    m, _, gripper = _module()
    for target in SEQUENCE[1 : SEQUENCE.index(Mode.MAPPING) + 1]:
        assert m.core.modes.request(target, "mission sequence")
    for _ in range(100):
        m.step()
    assert gripper.steps and gripper.released == []


def test_positive_control_a_release_needs_the_arm() -> None:
    """RELEASE_GRIPPER from the link (the acceptor verified its arm) releases; without the
    link's authority, or under any declared autonomy rule, it is refused."""
    m, _, gripper = _module()
    for target in SEQUENCE[1 : SEQUENCE.index(Mode.MAPPING) + 1]:
        assert m.core.modes.request(target, "mission sequence")
    assert not m.core.command("capture.RELEASE_GRIPPER").ok
    assert not m.core.command("capture.RELEASE_GRIPPER", authority="autonomy:AUTO_INFLATE").ok
    assert gripper.released == []
    assert m.core.command("capture.RELEASE_GRIPPER", authority="link").ok
    assert gripper.released == ["MAPPING"]
    for _ in range(400):  # a commanded release is no lost latch: no SAFE
        m.step()
    assert m.mode is not Mode.SAFE
