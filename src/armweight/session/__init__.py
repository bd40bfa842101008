"""Sessions on a device in real time: protocols as data, the host, the virtual device."""
