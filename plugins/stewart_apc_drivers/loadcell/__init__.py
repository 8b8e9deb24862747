"""Six-axis load cell on a serial line (an AMTI MC31-6 through an MSA-6 amplifier).

:mod:`.frames` reads and writes the configurable frame layouts, :mod:`.driver` is the
``loadcell_serial`` driver (counts through a 6x6 calibration matrix, tare, stall
detection) and :mod:`.sim` a peer that streams frames on a pty.
"""
