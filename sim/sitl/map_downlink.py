"""The SITL's map downlink: each live module's map file over its own emulated link (CFDP).

After the run's last frame, each live module's mapping app writes its map file
(``hal.map_file``) and the module's CFDP source entity (``drivers.cfdp_source``) sends it to
the ground's destination entity (``ground.cfdp_receiver``) over the module's ``RadioLink``
of the run (same 9600 bit/s, seed stream and outages), one module after another, stepped
in simulated time. What the TM still had in flight is archived first. This is driven by the
SITL, not yet scheduled by the flight software: the on-board packet link does not route
CFDP packets yet. Files land in ``<out>/maps`` (``bolas ground map <out>/maps``).
"""

from __future__ import annotations

import tempfile
import zlib
from pathlib import Path
from typing import Any

from drivers.cfdp_source import FileSender
from ground.cfdp_receiver import FileReceiver
from ground.map_transfer import run_transfer

#: longest a map transfer may take, simulated s
MAX_TRANSFER_S = 3600.0


def downlink_maps(run: Any) -> dict[str, Any]:
    """Deliver each live module's map; ``{"delivered", "per_module": {m: ...}}``."""
    apps = {}
    for k, mod in enumerate(run.modules):
        app = getattr(mod.obj, "apps", {}).get("mapping")
        if run.alive[k] and app is not None and hasattr(app, "map_file"):
            apps[k + 1] = app
    if not apps:
        return {"delivered": False, "per_module": {}, "reason": "no live module has a map"}
    links = run.ground.links
    t = max([run.t] + [lk.downlink.busy_until_s for lk in links.values()]) + 1.0
    run.ground.step(t)  # the telemetry still in flight reaches the archive first
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        ground_root = Path(tmp) / "ground" if run.out is None else Path(run.out) / "maps"
        for m, app in apps.items():
            data = app.map_file()
            board = Path(tmp) / f"board_m{m}"
            board.mkdir()
            (board / "map.bmap").write_bytes(data)
            tx, rx = FileSender(m, board), FileReceiver(m, ground_root)
            t0 = t
            tx.put("map.bmap", f"map_m{m}.bmap", t0)
            t = run_transfer(tx, rx, links[m], t0, t0 + MAX_TRANSFER_S)
            got = rx.received[0].read_bytes() if rx.received else b""
            out[str(m)] = {
                "delivered": tx.delivered and got == data,
                "bytes": len(data),
                "crc32": f"{zlib.crc32(data):08x}",
                "ground_crc32": f"{zlib.crc32(got):08x}" if got else None,
                "start_s": round(t0, 3),
                "duration_s": round(t - t0, 3),
                "file_data_bytes_sent": tx.stats.file_data_bytes,
                "resent_bytes": tx.stats.resent_bytes,
                "failure": tx.failed or (None if tx.delivered else "not finished in time"),
            }
    return {"delivered": all(v["delivered"] for v in out.values()), "per_module": out}
