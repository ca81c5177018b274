"""CAN wire format: ``bolas.dbc`` and its cantools codec (``drivers.can.codec``)."""
