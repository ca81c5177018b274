"""Command arguments: every out-of-range value is rejected with name, value and range;
the dispatcher verifies acceptance / start / completion and contains handler errors."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fsw.core.commands import (
    Arg,
    CommandArgs,
    CommandError,
    Verification,
    arg_table,
    command,
    validate_args,
)
from fsw.core.component import Component, Services
from fsw.core.dispatcher import CommandDispatcher

LO, HI = -2.5, 7.25
ILO, IHI = 0, 15


class FireArgs(CommandArgs):
    dwell_s: float = Arg(ge=LO, le=HI, units="s", description="dwell")
    nozzle: int = Arg(0, ge=ILO, le=IHI, description="nozzle index")


class Thruster(Component):
    NAME = "thruster"
    ID = 0x40

    @command(1, FireArgs)
    def fire(self, args: FireArgs) -> str:
        """Fire one nozzle."""
        if args.nozzle == 13:
            raise CommandError("nozzle 13 is blocked")
        if args.nozzle == 14:
            raise ZeroDivisionError("handler bug")
        return f"fired {args.nozzle} for {args.dwell_s} s"


outside = st.one_of(
    st.floats(max_value=LO, exclude_max=True, allow_nan=False, allow_infinity=False),
    st.floats(min_value=HI, exclude_min=True, allow_nan=False, allow_infinity=False),
)


@given(outside)
def test_every_out_of_range_float_is_rejected_with_a_clear_message(value: float) -> None:
    """Any dwell outside [LO, HI] is rejected; the message names the argument, the value
    given (repr) and the range with units."""
    with pytest.raises(ValueError) as info:
        validate_args("thruster.FIRE", FireArgs, {"dwell_s": value})
    msg = str(info.value)
    assert "argument 'dwell_s'" in msg and repr(value) in msg
    assert "out of range [-2.5, 7.25] s" in msg


@given(st.one_of(st.integers(max_value=ILO - 1), st.integers(min_value=IHI + 1)))
def test_every_out_of_range_int_is_rejected(value: int) -> None:
    """Any nozzle index outside [0, 15] is rejected with name, value and range."""
    with pytest.raises(ValueError) as info:
        validate_args("thruster.FIRE", FireArgs, {"dwell_s": 1.0, "nozzle": value})
    msg = str(info.value)
    assert f"argument 'nozzle' = {value!r} is out of range [0, 15]" in msg


@given(st.floats(LO, HI, allow_nan=False), st.integers(ILO, IHI))
def test_every_in_range_value_is_accepted(dwell: float, nozzle: int) -> None:
    """Values inside the declared ranges pass unchanged."""
    args = validate_args("x", FireArgs, {"dwell_s": dwell, "nozzle": nozzle})
    assert args.dwell_s == dwell and args.nozzle == nozzle


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, "fast", None])
def test_non_numbers_are_rejected_naming_the_argument(value: object) -> None:
    """NaN, infinities and non-numbers never reach a handler."""
    with pytest.raises(ValueError, match=r"argument 'dwell_s' = "):
        validate_args("thruster.FIRE", FireArgs, {"dwell_s": value})


def test_missing_and_unknown_arguments() -> None:
    """A missing argument names what is expected; an unknown one lists the real ones."""
    with pytest.raises(
        ValueError, match=r"'dwell_s' is missing \(expected f64 in \[-2.5, 7.25\] s"
    ):
        validate_args("thruster.FIRE", FireArgs, {})
    with pytest.raises(ValueError, match=r"unknown argument 'power' = 3 \(arguments: dwell_s"):
        validate_args("thruster.FIRE", FireArgs, {"dwell_s": 1.0, "power": 3})


def test_dispatcher_verification_stages() -> None:
    """Accepted+started+completed for a good command; failure at acceptance (handler never
    runs) for bad arguments or an unknown opcode; failure at execution for a handler error,
    including an unexpected exception, which is contained."""
    services = Services.create()
    d = CommandDispatcher(services)
    d.register(Thruster(services))
    ok = d.dispatch("thruster.FIRE", {"dwell_s": 1.0, "nozzle": 2})
    assert ok.ok and ok.stages == (
        Verification.ACCEPTED,
        Verification.STARTED,
        Verification.COMPLETED,
    )
    assert ok.opcode == 0x4001 and ok.message == "fired 2 for 1.0 s"
    bad = d.dispatch(0x4001, {"dwell_s": 99.0})
    assert bad.failed_at == "acceptance" and bad.stages == (Verification.FAILED,)
    assert "'dwell_s' = 99.0 is out of range" in bad.message and bad.opcode == 0x4001
    unknown = d.dispatch(0x4077)
    assert unknown.failed_at == "acceptance" and "unknown command 0x4077" in unknown.message
    blocked = d.dispatch("thruster.FIRE", {"dwell_s": 0.0, "nozzle": 13})
    assert blocked.failed_at == "execution" and blocked.message == "nozzle 13 is blocked"
    bug = d.dispatch("thruster.FIRE", {"dwell_s": 0.0, "nozzle": 14})
    assert bug.failed_at == "execution" and "ZeroDivisionError" in bug.message
    assert (d.accepted, d.rejected, d.failed) == (3, 2, 2)
    names = services.events.names()
    assert names.count("cmd.REJECTED") == 2 and names.count("cmd.FAILED") == 2
    with pytest.raises(ValueError, match=r"already used by thruster\.FIRE"):
        d.register(Thruster(Services.create()))


def test_arg_table_exports_ranges_and_units() -> None:
    """The dictionary view of an argument model carries type, units, range and default."""
    rows = {r["name"]: r for r in arg_table(FireArgs)}
    assert rows["dwell_s"]["type"] == "f64" and rows["dwell_s"]["units"] == "s"
    assert (rows["dwell_s"]["min"], rows["dwell_s"]["max"]) == (LO, HI)
    assert rows["nozzle"]["default"] == 0 and rows["nozzle"]["required"] is False


def test_duplicate_local_ids_fail_at_class_creation() -> None:
    """Declaring two commands with one local id is an error when the class is defined."""
    with pytest.raises(TypeError, match="reuses local id 1"):

        class Twice(Component):
            NAME = "twice"
            ID = 0x41

            @command(1)
            def a(self, args: CommandArgs) -> None: ...

            @command(1)
            def b(self, args: CommandArgs) -> None: ...
