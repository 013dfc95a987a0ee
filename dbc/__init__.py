"""The wire protocol: one DBC file, the only description of the bus (wire-protocol issue)."""
