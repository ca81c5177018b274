"""pytest plugin for ``make arm-check`` (loaded with ``-p pytest_arm``).

1. Hypothesis profile: under qemu user-mode emulation Python runs 10-50x slower than
   natively, so the per-example wall-clock deadline (200 ms by default) and the "data
   generation too slow" health check would measure the emulator, not the code. Both are
   off; the number of examples and every assertion stay as the tests define them.

2. Simulator-only libraries (scipy, numba, matplotlib, mujoco, coal, pymsis) are not on
   the flight computer, so they are not in the chroot either. A *test* module that needs
   one (e.g. a driver test talking to a ``sim.devices`` emulator) is skipped as a whole,
   with the library and the importing module named in the skip reason. When the import
   comes from flight code (``fsw``, ``hal``, ``drivers``) it stays a hard ImportError:
   that is exactly the defect this check exists to find.
"""

from __future__ import annotations

import importlib.abc
import sys
from typing import Any

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "arm-emulated", deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("arm-emulated")

SIM_ONLY = frozenset({"scipy", "numba", "matplotlib", "mujoco", "coal", "pymsis"})
FLIGHT = frozenset({"fsw", "hal", "drivers"})


def _importers() -> tuple[str, str]:
    """(module executing the import statement, outermost test module on the stack)."""
    importer, test = "?", "?"
    frame: Any = sys._getframe(2)
    while frame is not None:
        name = str(frame.f_globals.get("__name__", ""))
        filename = frame.f_code.co_filename
        if not filename.startswith("<frozen") and name not in (__name__, "importlib"):
            if importer == "?":
                importer = name
            if name.startswith("tests."):
                test = name
        frame = frame.f_back
    return importer, test


class _SimOnlySkip(importlib.abc.MetaPathFinder):
    """Turns a missing simulator-only library into a module-level skip (see docstring)."""

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> None:
        root = name.partition(".")[0]
        if root not in SIM_ONLY:
            return None
        for finder in sys.meta_path:
            if finder is self:
                continue
            find = getattr(finder, "find_spec", None)
            if find is not None and find(name, path, target) is not None:
                return None  # installed after all: import it normally
        importer, test = _importers()
        if importer.partition(".")[0] in FLIGHT:
            raise ImportError(
                f"flight module {importer} imports {name}, a simulator-only library that "
                "is not installed on the flight computer"
            )
        raise pytest.skip.Exception(
            f"{test}: needs {root} (simulator-only, not on the flight computer), "
            f"imported by {importer}",
            allow_module_level=True,
        )


sys.meta_path.insert(0, _SimOnlySkip())
