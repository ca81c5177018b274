"""The plant: physics, device emulators, scenes, de-orbit analysis; `sim.sitl` the SITL runner,
`sim.bench` the HIL bench server.
"""
