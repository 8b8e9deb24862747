"""CRC of an EPOS2 RS232 frame (EPOS2 Communication Guide, "CRC calculation").

The guide's ``CalcFieldCRC`` runs CRC-CCITT (polynomial 0x1021, start value 0) bit by
bit, most significant bit first, over 16-bit words: the header word
``OpCode << 8 | Len-1``, the data words, and a zero word in place of the CRC. Feeding
the 16 zero bits last is the textbook "augmented" form of the same CRC that
CRC-16/XMODEM computes directly, so the frame CRC equals XMODEM over each word's bytes
high byte first; ``binascii.crc_hqx`` computes that in C.
"""

import binascii


def frame_crc(opcode: int, data: bytes) -> int:
    """CRC of a frame with ``opcode`` and ``data`` (little-endian words, as sent)."""
    header = bytes((opcode, len(data) // 2 - 1))
    # Data words travel low byte first but enter the CRC as words, i.e. high byte first.
    swapped = bytes(data[i ^ 1] for i in range(len(data)))
    return binascii.crc_hqx(header + swapped, 0)
