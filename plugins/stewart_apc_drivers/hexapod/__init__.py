"""The hexapod controller link: six position-controlled legs behind a real-time controller.

:mod:`.wire` is the UDP datagram format (specified in ``docs/hexapod-wire-format.md``),
:mod:`.driver` the client driver ``hexapod_udp``, :mod:`.simulator` a peer that runs the
leg and platform plants in its own process, and :mod:`.fpga` the same interface mapped onto
an NI FPGA bitfile's registers through ``nifpga``.
"""
