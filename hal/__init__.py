"""Hardware abstraction layer: interfaces only.

``hal.transport``  byte-stream and CAN-frame transports (what a driver talks through);
``hal.health``     faults, link health and command results shared by every driver;
``hal.devices``    one protocol per device kind and the plain reading dataclasses they
                   return (every reading carries ``t_s`` and ``valid``; units in names).

This package imports nothing of the project (DESIGN.md) and holds no implementation.
"""
