"""Software-bus topics shared between apps, named once: an app publishes or subscribes
to these, never imports another app (import contract "fsw apps are independent")."""

from __future__ import annotations

#: vision pose readings (``hal.devices.PoseReading``), published by ``mapping``
POSE_TOPIC = "vision.pose"
#: tether tension at the load pin, N (float), published by ``propulsion``
TENSION_TOPIC = "tether.tension"
#: crosslink messages from the other modules (``hal.packet_link.CrosslinkMessage``), by ``comms``
CROSSLINK_TOPIC = "comms.crosslink"
