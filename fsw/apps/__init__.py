"""Mission apps: ADCS, propulsion, power, comms, vision/mapping, crawl, capture sequencer,
disposal, swarm. Talk to devices only through ``hal`` (``hal.devices``, ``hal.gripper``,
``hal.tether``) and to the ground and the other modules through ``hal.packet_link``.
Built and scheduled by the flight composition root ``fsw.flight``.

``COMPONENTS``: every app's component class, for the ground dictionary
(``bolas fsw dictionary``).
"""

from fsw.apps.adcs import Adcs
from fsw.apps.capture import CaptureSequencer
from fsw.apps.comms import Comms
from fsw.apps.crawl import Crawl
from fsw.apps.disposal import Disposal
from fsw.apps.mapping import Mapping
from fsw.apps.power import Power
from fsw.apps.propulsion import Propulsion
from fsw.apps.swarm import Swarm

COMPONENTS = (
    Adcs,
    Propulsion,
    Power,
    Comms,
    Mapping,
    CaptureSequencer,
    Disposal,
    Swarm,
    Crawl,
)

__all__ = [
    "COMPONENTS",
    "Adcs",
    "CaptureSequencer",
    "Comms",
    "Crawl",
    "Disposal",
    "Mapping",
    "Power",
    "Propulsion",
    "Swarm",
]
