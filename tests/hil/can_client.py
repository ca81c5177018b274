"""A CAN load generator for the bench (run inside the test's namespace).

``python tests/hil/can_client.py CHANNEL PORT N RATE``: sends ``N`` WHEEL_CMD queries
(mode 3, node 0, 8-byte classic frames) at ``RATE`` frames/s on python-can
``udp_multicast`` and collects the WHEEL_TLM replies (2 s after the last send at most).
Prints JSON: sent, replies, send and reply time spans (CLOCK_MONOTONIC seconds).
"""

from __future__ import annotations

import json
import sys
import time

from drivers.can.codec import default_codec
from drivers.transports.can_bus import CanBusConfig, PythonCanBus


def main() -> int:
    channel, port, n, rate = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
    cfg = CanBusConfig(interface="udp_multicast", channel=channel, options={"port": port})
    bus = PythonCanBus.open(cfg)
    codec = default_codec()
    reply_id = codec.filter_for("WHEEL_TLM", 0).can_id
    frames = [codec.encode("WHEEL_CMD", 0, {"Mode": 3, "Counter": i % 16}) for i in range(16)]
    replies, t_reply = 0, []
    t0 = time.monotonic()
    for i in range(n):
        due = t0 + i / rate
        while (now := time.monotonic()) < due:
            f = bus.receive(min(due - now, 0.001))
            if f is not None and f.arbitration_id == reply_id:
                replies += 1
                t_reply.append(time.monotonic())
        bus.send(frames[i % 16])
    t_sent = time.monotonic()
    end = t_sent + 2.0
    while replies < n and time.monotonic() < end:
        f = bus.receive(0.05)
        if f is not None and f.arbitration_id == reply_id:
            replies += 1
            t_reply.append(time.monotonic())
    bus.close()
    out = {"sent": n, "replies": replies, "t0": t0, "t_sent": t_sent,
           "t_first_reply": t_reply[0] if t_reply else None,
           "t_last_reply": t_reply[-1] if t_reply else None}  # fmt: skip
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
