"""Device drivers: each device's wire protocol over a `hal` transport; serial (pyserial), CAN
(python-can) and in-memory transports. Wire formats live here, once.
"""
