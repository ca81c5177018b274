"""Device emulators: the device side of every wire protocol in ``drivers``.

``sim.devices.plant``      what an emulator reads from / writes to the plant
                           (``PlantView``, ``PlantInputs``) and ``StandalonePlant``;
``sim.devices.faults``     per-device fault injection (pydantic ``FaultConfig``);
``sim.devices.endpoints``  device-side transports: COBS, KISS and CAN endpoints, run
                           synchronously in-process or on a thread on a real port;
``sim.devices.models``     device physics (battery, thruster, inflatable, wheel, IMU,
                           magnetorquers, ray-cast vision, radio link);
``sim.devices.<device>``   one emulator per device: requests in, replies out.
"""
