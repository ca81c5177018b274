"""Two-step commanding is declared once: the flight declaration is what both ends enforce.

Reference: issue 6 (critical commands arm-then-execute) and the F Prime rule that commands
are declared once and exported as the dictionary the ground reads.
"""

from __future__ import annotations

from fsw.core.dictionary import Dictionary as FlightDictionary
from fsw.flight import components, critical_opcodes
from ground.dictionary import Dictionary as GroundDictionary


def test_ground_sees_exactly_the_commands_the_flight_link_guards() -> None:
    exported = FlightDictionary(list(components())).export()
    ground = GroundDictionary.from_data(exported, source="fsw export")
    ground_critical = {c.opcode for c in ground.commands.values() if c.critical}
    assert ground_critical == set(critical_opcodes())
    assert ground.command("disposal.INFLATE").critical
    assert not ground.command("disposal.ARM").critical
