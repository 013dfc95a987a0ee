"""What runs on the bus: the plant and the VCU as CAN nodes over python-can, their clocks, logs and timing."""
