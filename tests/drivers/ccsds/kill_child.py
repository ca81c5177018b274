"""An acceptor on persistent state that SIGKILLs itself at one write point (tests only).

``python -m tests.drivers.ccsds.kill_child STATE PACKETS.json LOG K``: boots a
:class:`~drivers.ccsds.auth.TelecommandAcceptor` on ``STATE`` and feeds it the packets
(hex list). Every storage operation of ``drivers.ccsds.link_state`` (write, fsync,
rename, folder fsync) is counted; the K-th is preceded by ``kill -9`` of this process
(K beyond the last: no kill). Each accepted sequence number is appended to ``LOG`` the
moment ``accept`` returns it — the moment the command would take effect.
"""

from __future__ import annotations

import json
import os
import signal
import sys
from pathlib import Path
from typing import Any

from drivers.ccsds import link_state
from drivers.ccsds.auth import Accepted, TelecommandAcceptor
from drivers.ccsds.link_state import LinkStateStore

KEY = bytes(range(32))
RESYNC_OPCODE = 0x2302


class _KillingOs:
    """``os`` for link_state: the same functions, with a kill before the K-th write op."""

    def __init__(self, kill_at: int) -> None:
        self.kill_at, self.ops = kill_at, 0

    def __getattr__(self, name: str) -> Any:
        real = getattr(os, name)
        if name not in ("write", "fsync", "replace"):
            return real

        def op(*args: Any) -> Any:
            self.ops += 1
            if self.ops == self.kill_at:
                os.kill(os.getpid(), signal.SIGKILL)
            return real(*args)

        return op


def main(state: str, packets: str, log: str, kill_at: int) -> None:
    link_state.os = _KillingOs(kill_at)  # type: ignore[assignment]
    acceptor = TelecommandAcceptor(1, KEY, store=LinkStateStore(state), resync_opcode=RESYNC_OPCODE)
    with open(log, "a", buffering=1) as out:
        out.write(f"boot locked={acceptor.locked} nonce={acceptor.resync_nonce}\n")
        for raw in json.loads(Path(packets).read_text()):
            result = acceptor.accept(bytes.fromhex(raw), 0.0)
            if isinstance(result, Accepted):
                out.write(f"accepted {result.packet.sequence_number}\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]))
