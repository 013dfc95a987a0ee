"""Float64 physics, the truth: vehicle, IPMSM, inverter and gear, battery, cycles, driver."""
