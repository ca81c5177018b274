"""Suite-wide test settings.

Hypothesis: on a developer's machine every run draws new examples (so the property tests
keep looking for counterexamples); under CI (``CI`` set, as `.ci/run` runs) the ``ci``
profile derandomises them, so a landing is judged on a reproducible set of examples and
a counterexample found locally is fixed, not met by chance in CI. No deadline in either:
the machines are shared and timing is not what these tests check.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("dev", deadline=None)
settings.register_profile("ci", deadline=None, derandomize=True, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
