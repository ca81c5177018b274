"""Device emulators: the device side of every wire protocol, backed by plant state or device
models.
"""
