"""Flight software: what runs on the module's ARM computer (core services and mission apps)."""
