"""Fault injection between the nodes, and the reliability campaign that judges the VCU under each fault."""
