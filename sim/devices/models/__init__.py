"""Device physics used by the emulators (pure numpy; no wire formats here)."""
