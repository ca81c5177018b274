"""Message layouts of the serial devices, shared by drivers and emulators."""
