"""EPOS2 RS232: CRC, framing and the driver against a simulated EPOS2 on a pty."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from stewart_apc_drivers.epos2.crc import crc_ccitt_words, frame_crc
from stewart_apc_drivers.epos2.frame import (
    MAX_WORDS,
    Frame,
    answer_data,
    decode_frame,
    encode_frame,
    read_object_request,
    write_object_request,
)

from stewart_apc.drivers import ChecksumError, DriverFault, ObjectAccessError, ProtocolError


def calc_field_crc(words):
    """The Communication Guide's CalcFieldCRC, bit by bit, kept independent of crc.py."""
    crc = 0
    for word in words:
        shifter = 0x8000
        while shifter:
            carry = crc & 0x8000
            crc = (crc << 1) & 0xFFFF
            if word & shifter:
                crc += 1
            if carry:
                crc ^= 0x1021
            shifter >>= 1
    return crc


def test_crc_matches_the_guides_worked_example():
    # maxon's worked ReadObject example (Communication Guide, "Example: command
    # instruction"): request words 0x0260 0xB001 0x0030 -> CRC 0x622E, answer words
    # 0x0400 0x0000 0x0000 0x9001 0x0000 -> CRC 0x5C9A.
    assert crc_ccitt_words([0x0260, 0xB001, 0x0030]) == 0x622E
    assert crc_ccitt_words([0x0400, 0x0000, 0x0000, 0x9001, 0x0000]) == 0x5C9A
    assert calc_field_crc([0x0260, 0xB001, 0x0030, 0x0000]) == 0x622E


def test_crc_over_a_frame_with_its_crc_in_place_is_zero():
    assert calc_field_crc([0x0260, 0xB001, 0x0030, 0x622E]) == 0


def xmodem(data):
    """CRC-16/XMODEM byte by byte (poly 0x1021, start 0, no reflection, no final xor)."""
    crc = 0
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def test_crc_is_crc16_xmodem_over_words_high_byte_first():
    assert xmodem(b"123456789") == 0x31C3
    words = [0x3132, 0x3334, 0x3536, 0x3738]
    assert crc_ccitt_words(words) == xmodem(b"12345678") == calc_field_crc([*words, 0])


@given(st.lists(st.integers(0, 0xFFFF), max_size=40))
def test_word_crc_equals_the_guides_bitwise_algorithm(words):
    assert crc_ccitt_words(words) == calc_field_crc([*words, 0])


@given(
    st.integers(0, 0xFF), st.binary(min_size=1, max_size=40).map(lambda b: b + b"\0" * (len(b) % 2))
)
def test_frame_crc_is_calcfieldcrc_over_header_and_little_endian_words(opcode, data):
    words = [opcode << 8 | (len(data) // 2 - 1)]
    words += [int.from_bytes(data[i : i + 2], "little") for i in range(0, len(data), 2)]
    assert frame_crc(opcode, data) == calc_field_crc([*words, 0])


def test_write_object_frame_layout_matches_the_guide():
    # WriteObject controlword 0x6040:00 = 0x000F on node 1: header word 0x1103 sent as
    # OpCode then Len-1, then index, subindex, node ID and the data low byte first.
    raw = encode_frame(write_object_request(1, 0x6040, 0, (0x000F).to_bytes(2, "little")))
    assert raw[:10] == bytes([0x11, 0x03, 0x40, 0x60, 0x00, 0x01, 0x0F, 0x00, 0x00, 0x00])
    crc = calc_field_crc([0x1103, 0x6040, 0x0100, 0x000F, 0x0000, 0x0000])
    assert raw[10:] == crc.to_bytes(2, "little")


def test_read_object_frame_layout():
    raw = encode_frame(read_object_request(2, 0x6064, 0))
    assert raw[:6] == bytes([0x10, 0x01, 0x64, 0x60, 0x00, 0x02])


frames = st.builds(
    Frame,
    st.integers(0, 0xFF),
    st.integers(1, MAX_WORDS).flatmap(lambda n: st.binary(min_size=2 * n, max_size=2 * n)),
)


@given(frames)
def test_encode_then_decode_is_identity(frame):
    assert decode_frame(encode_frame(frame)) == frame


@given(frames, st.data())
def test_any_single_bit_flip_in_data_or_crc_is_caught(frame, data):
    raw = bytearray(encode_frame(frame))
    position = data.draw(st.integers(2, len(raw) - 1))
    raw[position] ^= 1 << data.draw(st.integers(0, 7))
    with pytest.raises(ChecksumError):
        decode_frame(bytes(raw))


@pytest.mark.timeout(60)
@settings(max_examples=500)
@given(st.binary(max_size=600))
def test_decoder_fuzz_random_bytes_give_a_frame_or_a_typed_error(raw):
    try:
        frame = decode_frame(raw)
    except DriverFault as error:
        assert isinstance(error, ProtocolError | ChecksumError)
        assert str(error)
    else:
        assert encode_frame(frame) == raw


def test_answer_error_code_is_decoded():
    answer = Frame(0x00, (0x06020000).to_bytes(4, "little") + bytes(4))
    with pytest.raises(ObjectAccessError, match="object does not exist") as caught:
        answer_data(answer, 0x5FFF, 0)
    assert caught.value.code == 0x06020000


def test_answer_data_follows_the_error_code():
    answer = Frame(0x00, bytes(4) + (-5).to_bytes(4, "little", signed=True))
    assert int.from_bytes(answer_data(answer, 0x6064, 0), "little", signed=True) == -5


@pytest.mark.parametrize("data", [b"", b"\x01", bytes(2 * MAX_WORDS + 2)])
def test_frame_rejects_data_that_is_not_whole_words_within_the_length_byte(data):
    with pytest.raises(ProtocolError):
        Frame(0x10, data)
