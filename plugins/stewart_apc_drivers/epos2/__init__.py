"""Maxon EPOS2 drivers (RS232 and CANopen) for the redundant, force-controlled leg.

Both transports share the CiA 402 logic in :mod:`.device`; :mod:`.sim` holds simulated
EPOS2 peers that speak the same bytes, for tests and for running without the rig.
"""
