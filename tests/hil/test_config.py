"""``BenchConfig`` validation and the flight-config rendering (``sim.bench``).

Reference: the layout documented in ``sim/bench/config.py``; every bad input raises a
``ValidationError`` / ``ValueError`` naming the field, the value and what was expected.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydantic import ValidationError

from fsw.flight.config import FlightConfig
from sim.bench.cli import render_flight_config
from sim.bench.config import BENCH_DEVICES, CAN_DEVICES, BenchConfig

CONFIGS = Path(__file__).resolve().parents[2] / "sim" / "bench" / "configs"
CAN_BUS = {"interface": "udp_multicast", "channel": "239.74.0.1", "bitrate": 1000000}


@pytest.mark.parametrize("name", ["bench.toml", "bench_faults.toml"])
def test_example_benches_validate(name: str) -> None:
    """The shipped benches validate and serve all ten devices, each once."""
    cfg = BenchConfig.from_toml(CONFIGS / name)
    assert sorted(cfg.devices()) == sorted(BENCH_DEVICES)


@pytest.mark.parametrize("name", ["flight.toml", "flight_faults.toml"])
def test_example_flight_configs_render_and_validate(name: str) -> None:
    """The flight templates, with pty paths put in, are valid ``FlightConfig``s whose CAN
    channel and port agree with the matching bench."""
    ports = {"serial": {"vision": {"path": "/dev/pts/7"}, "uhf": {"path": "/dev/pts/8"}}}
    text = render_flight_config((CONFIGS / name).read_text(), ports)
    flight = FlightConfig.model_validate(tomllib.loads(text))
    assert flight.serial["vision"].url == "/dev/pts/7"
    bench = BenchConfig.from_toml(CONFIGS / name.replace("flight", "bench"))
    assert flight.can["can0"].channel == bench.can["can0"].bus.channel
    assert flight.can["can0"].options == bench.can["can0"].bus.options
    assert flight.serial["uhf"].baudrate == bench.serial["uhf"].baudrate


def test_render_names_a_missing_port() -> None:
    """A placeholder that is no serial port of the bench is named in the error."""
    with pytest.raises(ValueError, match=r"\$\{gps\}"):
        render_flight_config('url = "${gps}"', {"serial": {"vision": {"path": "/x"}}})


def test_device_on_two_ports_rejected() -> None:
    """A device on two ports: the error names it and both places."""
    with pytest.raises(ValidationError, match=r"'imu' is already on can\.a"):
        BenchConfig.model_validate(
            {
                "can": {
                    "a": {"bus": CAN_BUS, "devices": ["imu"]},
                    "b": {"bus": CAN_BUS, "devices": ["imu"]},
                }
            }
        )


@given(st.text(min_size=1, max_size=12).filter(lambda s: s not in BENCH_DEVICES))
def test_unknown_device_names_rejected(name: str) -> None:
    """Unknown names in faults, in a CAN device list, or as a serial device are rejected
    and named."""
    with pytest.raises(ValidationError, match="unknown device"):
        BenchConfig.model_validate(
            {"can": {"a": {"bus": CAN_BUS}}, "faults": {name: {"drop_probability": 0.1}}}
        )
    with pytest.raises(ValidationError, match="not CAN devices"):
        BenchConfig.model_validate({"can": {"a": {"bus": CAN_BUS, "devices": [name]}}})
    with pytest.raises(ValidationError, match="expected a serial device"):
        BenchConfig.model_validate({"serial": {"a": {"device": name}}})


@given(st.sampled_from(CAN_DEVICES))
def test_faults_for_a_device_not_served_rejected(name: str) -> None:
    """Faults for a device on no port of the bench are an error, not silently unused."""
    with pytest.raises(ValidationError, match="on no port"):
        BenchConfig.model_validate(
            {"serial": {"v": {"device": "vision"}}, "faults": {name: {"dead": True}}}
        )


def test_can_without_bitrate_and_empty_bench_rejected() -> None:
    """No bit rate (pacing and bus load need it) and a bench with no port: errors."""
    with pytest.raises(ValidationError, match="bitrate missing"):
        BenchConfig.model_validate({"can": {"a": {"bus": {"interface": "virtual"}}}})
    with pytest.raises(ValidationError, match="serve nothing"):
        BenchConfig.model_validate({})
    with pytest.raises(ValidationError, match="probability"):
        BenchConfig.model_validate(
            {"serial": {"v": {"device": "vision"}}, "faults": {"vision": {"drop_probability": 2}}}
        )


def test_missing_file_and_bad_toml(tmp_path: Path) -> None:
    """``from_toml``: a missing file and broken TOML give a ValueError naming the path."""
    with pytest.raises(ValueError, match="no such file"):
        BenchConfig.from_toml(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[serial\n")
    with pytest.raises(ValueError, match="not valid TOML"):
        BenchConfig.from_toml(bad)
