"""Yamcs as the operator console: finding its jars and Java, writing an instance
configuration with the MDB generated from the flight dictionary, checking the MDB with
Yamcs's own loader (``ground.yamcs.instance``)."""
