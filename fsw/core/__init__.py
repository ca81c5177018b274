"""Flight-software core: scheduler, clock, software bus, commands, telemetry, events,
parameters, modes, health. Imports nothing outside `hal`.
"""
