"""The HIL bench server: device emulators and a plant in wall-clock real time, each device
on a real port (a pty pair or a given serial path; a python-can channel), with the bus
timing of the real links (UART 8N1 at its baud rate, CAN at its bit rate) and optional
injected errors (``sim.devices.faults.FaultConfig``).

``bolas hil serve --config BENCH.toml [--ports-out PORTS.json] [--truth-out TRUTH.json]``
(``sim.bench.cli``). Modules: ``config`` (``BenchConfig``, TOML), ``timing`` (wire time of
a byte and of a CAN frame), ``wire`` (paced byte stream, paced CAN hub with bus load),
``plant`` (``BenchPlant``: attitude + wheels + thrust), ``server`` (``BenchServer``).
"""
