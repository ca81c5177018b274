"""Device drivers: each device's wire protocol over a ``hal`` transport.

``drivers.framing``   COBS + length + CRC-32C serial framing, resynchronising stream decoder;
``drivers.kiss``      KISS (with optional SMACK CRC) framing, reused by the ground segment;
``drivers.transfer``  multi-frame transfers (chunks, sequence numbers, CRC-32);
``drivers.can``       the DBC file and its cantools codec (counter + CRC-8 per frame);
``drivers.link``      request/response engines with retries, timeouts and health;
``drivers.protocols`` message layouts of the serial devices (vision, radio);
``drivers.devices``   one driver per device; ``drivers.transports`` serial, CAN, memory.

Imports only ``hal`` of the project. See ``drivers/README.md`` for the bus of each device.
"""
