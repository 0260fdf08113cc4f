"""Units a plain CSV may declare, and time units, with the SI unit and factor they are converted to.
The conversion is ingest's (this module enters its cache key); the schema only checks the names."""

#: Units a plain CSV may declare, with the SI unit and factor they are converted to.
UNIT_TO_SI = {
    "m": ("m", 1.0), "cm": ("m", 1e-2), "mm": ("m", 1e-3),
    "rad": ("rad", 1.0), "deg": ("rad", 3.141592653589793 / 180.0),
    "m/s": ("m/s", 1.0), "rad/s": ("rad/s", 1.0), "N": ("N", 1.0), "Nm": ("N m", 1.0), "1": ("1", 1.0),
}
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
