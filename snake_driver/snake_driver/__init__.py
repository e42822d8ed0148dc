"""RS422 module-bus protocol, the bus_driver lifecycle node and the bus_emulator."""
