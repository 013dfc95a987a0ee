"""Wiring: the `shuttle-hil` command, and later the CAN nodes of the HIL bench."""
