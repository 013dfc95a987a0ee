"""The controllers under test: the Python firmware model and the C VCU (host build, ctypes), and the target checks."""
