"""Maxon EPOS2 drivers (RS232 and CANopen) for the redundant, force-controlled leg.

Both transports share the CiA 402 logic in :mod:`.device`. For tests and for running
without the rig, :mod:`.simulated_drive` is a simulated EPOS2, served in the same bytes
by :mod:`.rs232_peer` on a pty and by :mod:`.canopen_peer` on a CAN bus.
"""
