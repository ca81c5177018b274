"""The example in fsw/core/README.md runs as written (it is the API other apps copy)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[3] / "fsw" / "core" / "README.md"


def test_readme_example_runs() -> None:
    """Execute the README's python block; its own asserts state the expected behaviour."""
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) == 1
    exec(compile(blocks[0], str(README), "exec"), {"__name__": "readme_example"})
