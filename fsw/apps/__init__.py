"""Mission apps: ADCS, propulsion, power, comms, vision/mapping, capture sequencer, disposal,
swarm. Talk to devices only through `hal`.
"""
