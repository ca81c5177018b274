"""FlightCore: one module's services wired together, booting on good and bad files."""

from __future__ import annotations

from pathlib import Path

import pytest

from fsw.core.executive import FlightCore


def test_boot_save_reboot_and_corrupt_file(tmp_path: Path) -> None:
    """A parameter changed by command and SAVEd survives a reboot; after the file is
    damaged the next boot uses defaults, raises LOAD_FAILED and still runs frames."""
    path = tmp_path / "module1.params"
    core = FlightCore({"parameter_file": str(path)})
    core.start()
    assert core.command("params.SET_PARAM", {"name": "health.KICK_PERIOD", "value": 2.0}).ok
    assert core.command("params.SAVE").ok
    again = FlightCore({"parameter_file": str(path)})
    assert again.start().ok and again.parameters.get("health.KICK_PERIOD") == 2.0
    data = bytearray(path.read_bytes())
    data[20] ^= 0x04
    path.write_bytes(bytes(data))
    third = FlightCore({"parameter_file": str(path)})
    result = third.start()
    assert not result.ok and "CRC-32" in result.reason
    assert third.parameters.get("health.KICK_PERIOD") == 1.0
    assert "params.LOAD_FAILED" in third.events.names()
    assert third.run(frames=5) == 5


def test_out_of_range_parameter_command_changes_nothing() -> None:
    """SET_PARAM outside the declared range fails at execution with the range named."""
    core = FlightCore()
    r = core.command("params.SET_PARAM", {"name": "health.KICK_PERIOD", "value": 100.0})
    assert not r.ok and "out of range [0.02, 60] s" in r.message
    assert core.parameters.get("health.KICK_PERIOD") == 1.0


def test_bad_config_is_refused_with_the_field() -> None:
    """The core configuration is validated (pydantic) before anything is built."""
    with pytest.raises(ValueError, match="module_id"):
        FlightCore({"module_id": 0})
    with pytest.raises(ValueError, match=r"group = 'warp'"):
        FlightCore({"service_group": "warp"})
