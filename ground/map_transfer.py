"""One CFDP file transfer over an emulated ``RadioLink``, stepped in simulated time.

Each step of ``dt_s``: downlink arrivals go to the ground's receiver (its answers onto the
uplink), the receiver's timers run, uplink arrivals go to the module's sender (its answers
onto the downlink), and the sender sends its next PDU when the downlink transmitter is
free. Ends when the sender knows the file delivered (and the ground has nothing left to
send) or at ``t_max_s``. Used by the tests and by the SITL's map downlink.
"""

from __future__ import annotations

from drivers.cfdp_source import FileSender
from ground.cfdp_receiver import FileReceiver
from ground.link import RadioLink


def run_transfer(
    tx: FileSender, rx: FileReceiver, link: RadioLink, t0_s: float, t_max_s: float,
    dt_s: float = 0.05,
) -> float:  # fmt: skip
    """Step the transfer from ``t0_s``; returns the time it ended (delivered or ``t_max_s``)."""
    t = t0_s
    n = 0
    while t < t_max_s and not (tx.delivered and not rx.handler.packets_ready):
        n += 1
        t = t0_s + n * dt_s
        for d in link.downlink.poll(t):
            for f in rx.receive(d.frame, t):
                link.uplink.send(t, f)
        for f in rx.step(t):
            link.uplink.send(t, f)
        for d in link.uplink.poll(t):
            for f in tx.receive(d.frame, t):
                link.downlink.send(t, f)
        if link.downlink.busy_until_s <= t:
            for f in tx.step(t):
                link.downlink.send(t, f)
    return t
