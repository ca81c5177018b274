"""The flight packages import and run with only the core (ARM board) dependencies.

What goes on the flight computer is ``pip install bolas`` with no extras, so ``fsw``,
``hal`` and ``drivers`` must neither import nor need the simulator-only libraries. Two
facts are checked here:

1. In a fresh interpreter where every simulator-only library is made unimportable (a
   ``sys.meta_path`` finder installed before anything else raises ``ImportError`` for
   them), every module under ``fsw``, ``hal`` and ``drivers`` (found with ``pkgutil``, so
   new modules are covered without touching this file) imports, and real flight work
   runs: a scheduler on a simulated clock dispatches its rate groups at the documented
   rates, a telemetry packet survives CCSDS + KISS framing, and a CAN frame survives the
   DBC codec. The reference for each result is the documented rule recomputed here
   (activations = frames / (base / rate); decode(encode(x)) == x).
2. ``[project] dependencies`` in ``pyproject.toml`` (the core install) names none of the
   simulator-only libraries.

``import-linter`` checks the static imports; this test also catches imports that only
happen at run time (``importlib``, lazy imports inside functions that the work exercises).
"""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

#: Libraries only the simulator, the bench or the tests use: never on the flight computer.
SIM_ONLY = ("scipy", "numba", "matplotlib", "mujoco", "coal", "pymsis")
#: Packages that make up the flight software.
FLIGHT_PACKAGES = ("fsw", "hal", "drivers")

# Runs in a child interpreter: blocker first, then the walk, then the work. Prints one
# line "FLIGHT-ONLY OK <n modules>" on success; any failure is an exception (exit 1).
_CHILD = r"""
import importlib
import importlib.abc
import sys

BLOCKED = frozenset({blocked!r})


class _Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in BLOCKED:
            raise ImportError(f"{{name}} is simulator-only and blocked in flight code")
        return None


for _name in list(sys.modules):
    if _name.partition(".")[0] in BLOCKED:
        del sys.modules[_name]
sys.meta_path.insert(0, _Block())
for _lib in BLOCKED:  # the blocker really blocks
    try:
        importlib.import_module(_lib)
    except ImportError:
        pass
    else:
        raise AssertionError(f"blocker let {{_lib}} through")

import pkgutil

modules = []
for pkg_name in {packages!r}:
    pkg = importlib.import_module(pkg_name)
    modules.append(pkg_name)
    for info in pkgutil.walk_packages(pkg.__path__, prefix=pkg_name + "."):
        importlib.import_module(info.name)
        modules.append(info.name)
if len(modules) < 3:
    raise AssertionError(f"walk found only {{modules}}")

# ---- work 1: scheduler on a simulated clock, rate groups at their documented rates
from fsw.core.clock import SimulatedClock
from fsw.core.scheduler import Scheduler, SchedulerConfig

config = SchedulerConfig(
    base_rate_hz=50.0,
    groups=[
        {{"name": "fast", "rate_hz": 50.0}},
        {{"name": "medium", "rate_hz": 10.0, "offset_frames": 3}},
        {{"name": "slow", "rate_hz": 1.0}},
    ],
)
clock = SimulatedClock()
sched = Scheduler(config, clock)
counts = {{"fast": 0, "medium": 0, "slow": 0}}
for group in counts:
    sched.add_task(group, lambda g=group: counts.__setitem__(g, counts[g] + 1), group)
frames = 150
ran = sched.run(frames=frames)
assert ran == frames, ran
expected = {{"fast": 150, "medium": 30, "slow": 3}}  # frames / (base / rate)
assert counts == expected, (counts, expected)
assert clock.now_ns() == (frames - 1) * 20_000_000, clock.now_ns()  # frame k at k * 20 ms
assert sched.skipped_frames == 0 and sched.overruns == 0 and sched.faults == 0

# ---- work 2: a telemetry packet through CCSDS space packet + KISS framing and back
from drivers.ccsds import build_tm, decode_frame, encode_frame, parse_tm

payload = bytes(range(256)) + b"\xc0\xdb\x00"  # includes KISS FEND/FESC bytes
raw = build_tm(7, 1234, 3, 25, 8765.25, payload, message_counter=9)
port, packet = decode_frame(encode_frame(raw, port=2))
tm = parse_tm(packet)
assert port == 2 and packet == raw
assert (tm.apid, tm.seq_count, tm.service, tm.subtype) == (7, 1234, 3, 25), tm
assert tm.source_data == payload and tm.message_counter == 9
assert abs(tm.t_s - 8765.25) < 1e-3, tm.t_s

# ---- work 3: every DBC message through the CAN codec (cantools + CRC-8) and back
from drivers.can.codec import default_codec

codec = default_codec()
n_can = 0
for msg in codec.db.messages:
    if msg.frame_id & 0xF:  # a node instance: encoded as a node of its base message
        continue
    signals = {{}}
    for s in msg.signals:
        if s.name == "Crc":
            continue
        lo = s.minimum if s.minimum is not None else 0.0
        hi = s.maximum if s.maximum is not None else lo
        signals[s.name] = s.scale * round(((lo + hi) / 2 - s.offset) / s.scale) + s.offset
        if not lo <= signals[s.name] <= hi:
            signals[s.name] = lo
    frame = codec.encode(msg.name, 1, signals)
    back = codec.decode(frame)
    assert back.name == msg.name and back.node == 1, back
    for k, v in signals.items():
        tol = abs(msg.get_signal_by_name(k).scale) * 1e-6 + 1e-9
        assert abs(back.signals[k] - v) <= tol, (msg.name, k, v, back)
    n_can += 1
assert n_can >= 1

loaded = sorted({{m.partition(".")[0] for m in sys.modules}} & BLOCKED)
assert not loaded, f"simulator-only libraries loaded: {{loaded}}"
stray = sorted(m for m in sys.modules if m.partition(".")[0] in ("sim", "ground"))
assert not stray, f"flight code pulled in simulator/ground modules: {{stray}}"
print(f"FLIGHT-ONLY OK {{len(modules)}} modules, {{n_can}} CAN messages")
"""


def _child_source() -> str:
    return textwrap.dedent(_CHILD).format(blocked=SIM_ONLY, packages=FLIGHT_PACKAGES)


def test_flight_packages_import_and_run_without_simulator_libraries() -> None:
    """Every fsw/hal/drivers module imports, and a scheduler, the CCSDS/KISS link and the
    CAN codec run, with scipy, numba, matplotlib, mujoco, coal and pymsis unimportable.

    Reference: scheduler activations per group = frames / (base_rate / rate) (the rule in
    fsw/core/scheduler.py); codecs satisfy decode(encode(x)) == x.
    """
    proc = subprocess.run(
        [sys.executable, "-c", _child_source()],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, f"child failed:\n{proc.stdout}\n{proc.stderr}"
    assert "FLIGHT-ONLY OK" in proc.stdout, proc.stdout


def test_blocker_is_effective() -> None:
    """Control for the test above: with the same blocker, importing a blocked library in
    the child fails, so a flight module that imported one would fail too."""
    code = _child_source().split("import pkgutil", 1)[0] + "import scipy.linalg\n"
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=False
    )
    assert proc.returncode != 0
    assert "simulator-only and blocked" in proc.stderr, proc.stderr


def _requirement_name(spec: str) -> str:
    """PEP 508 requirement -> normalised distribution name (PEP 503)."""
    match = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", spec)
    if match is None:
        raise ValueError(f"dependency {spec!r} does not start with a distribution name")
    return re.sub(r"[-_.]+", "-", match.group(1)).lower()


def test_core_dependencies_name_no_simulator_library() -> None:
    """``[project] dependencies`` (what the ARM board installs) name none of the
    simulator-only libraries; they stay in optional extras. Reference: pyproject.toml,
    parsed with tomllib."""
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    core = {_requirement_name(s) for s in project["dependencies"]}
    assert core, "no core dependencies found"
    assert "numpy" in core  # the parse finds real names
    forbidden = {"scipy", "numba", "matplotlib", "mujoco", "coal", "pymsis", "bsk", "pillow"}
    assert not core & forbidden, f"core dependencies include {sorted(core & forbidden)}"


@pytest.mark.parametrize(
    ("spec", "name"),
    [
        ("numpy>=1.26", "numpy"),
        ("crcmod-plus>=2.1", "crcmod-plus"),
        ("Python_Can[x]", "python-can"),
    ],
)
def test_requirement_name(spec: str, name: str) -> None:
    """PEP 503 normalisation of requirement names (reference: PEP 503 examples)."""
    assert _requirement_name(spec) == name
