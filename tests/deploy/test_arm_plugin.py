"""deploy/arm/pytest_arm.py: a missing simulator-only library skips a *test* module but
stays a hard ImportError when flight code imports it.

Reference: the plugin's documented rule (module docstring). Checked in a child
interpreter whose ``sys.path`` no longer reaches site-packages after pytest and hypothesis
are loaded, so scipy is as absent as in the arm64 chroot.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

_CHILD = textwrap.dedent(
    r"""
    import sys
    import pytest, hypothesis  # loaded while site-packages is still on the path
    for name in [m for m in sys.modules if m.partition(".")[0] == "scipy"]:
        del sys.modules[name]
    sys.path[:] = [p for p in sys.path if "site-packages" not in p and "dist-packages" not in p]
    sys.path.insert(0, {plugin_dir!r})
    import pytest_arm

    def run_as(module_name, source):
        exec(compile(source, "<" + module_name + ">", "exec"), {{"__name__": module_name}})

    try:
        run_as("tests.sim.test_x", "import scipy.spatial")
    except pytest.skip.Exception as skip:
        assert skip.allow_module_level, skip
        assert "tests.sim.test_x" in skip.msg and "scipy" in skip.msg, skip.msg
    else:
        raise AssertionError("a test importing scipy was not skipped")

    try:
        run_as("fsw.core.fake", "import scipy")
    except pytest.skip.Exception:
        raise AssertionError("flight code importing scipy was skipped, not failed")
    except ImportError as error:
        assert "flight module fsw.core.fake imports scipy" in str(error), error
    else:
        raise AssertionError("flight code imported scipy")

    run_as("tests.x", "import json")  # other imports are untouched
    print("PLUGIN OK")
    """
)


def test_plugin_skips_tests_but_fails_flight_code_on_missing_sim_library() -> None:
    """scipy unreachable: imported from a test module -> module-level skip naming the test
    and the library; imported from an ``fsw`` module -> ImportError naming the module."""
    code = _CHILD.format(plugin_dir=str(REPO / "deploy" / "arm"))
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "PLUGIN OK" in proc.stdout
