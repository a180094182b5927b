"""Fakes that stand in for hardware and daemons at their protocol boundary."""
