"""Keep numba's on-disk cache of this package consistent across modules.

numba's ``cache=True`` keys a cached function on its own source file only: a compiled
stepper in ``steppers.py`` that inlines kernels from ``kernels.py`` or
``sim.physics.contact`` keeps the old kernel code after those files change. On import we
hash every source these caches depend on and, when the hash differs from the one stored
next to the cache, drop this package's cache files (they are rebuilt on first call).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

_HERE = Path(__file__).parent
_SOURCES = ("kernels.py", "steppers.py", "scratch.py", "contact/*.py")


def refresh() -> bool:
    """Delete stale ``__pycache__/*.nbi|*.nbc`` of ``sim/physics``; True if it did."""
    digest = hashlib.sha256()
    for pattern in _SOURCES:
        for path in sorted(_HERE.glob(pattern)):
            digest.update(path.name.encode())
            digest.update(path.read_bytes())
    cache = _HERE / "__pycache__"
    stamp = cache / "numba_sources.sha256"
    now = digest.hexdigest()
    try:
        if stamp.read_text() == now:
            return False
    except OSError:
        pass
    stale = False
    if cache.is_dir():
        for f in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
            try:
                f.unlink()
                stale = True
            except OSError:
                pass
    try:
        cache.mkdir(exist_ok=True)
        stamp.write_text(now)
    except OSError:
        pass  # read-only install: numba will not cache there either
    return stale
