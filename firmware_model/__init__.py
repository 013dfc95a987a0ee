"""The VCU as it will run on a 32-bit microcontroller (integer fixed point).

Empty until the firmware issue: it will import nothing from `plant` or `hil`.
"""
