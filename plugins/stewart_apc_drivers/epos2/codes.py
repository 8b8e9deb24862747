"""Readable messages for the numbers an EPOS2 reports.

Abort codes come back from SDO transfers and, with the same values, as the error code
of RS232 answer frames (CiA 301 plus maxon's 0x0F00xxxx communication errors). Device
error codes appear in 0x603F and the error history 0x1003 (EPOS2 Firmware
Specification, "Error code definition").
"""

ABORT_CODES = {
    0x05030000: "toggle bit not alternated",
    0x05040000: "SDO protocol timed out",
    0x05040001: "command specifier not valid or unknown",
    0x05040002: "invalid block size",
    0x05040003: "invalid sequence number",
    0x05040004: "CRC error",
    0x05040005: "out of memory",
    0x06010000: "unsupported access to an object",
    0x06010001: "attempt to read a write-only object",
    0x06010002: "attempt to write a read-only object",
    0x06020000: "object does not exist in the object dictionary",
    0x06040041: "object cannot be mapped to the PDO",
    0x06040042: "number and length of mapped objects would exceed the PDO length",
    0x06040043: "general parameter incompatibility",
    0x06040047: "general internal incompatibility in the device",
    0x06060000: "access failed due to a hardware error",
    0x06070010: "data type does not match, length of service parameter does not match",
    0x06070012: "data type does not match, length of service parameter too high",
    0x06070013: "data type does not match, length of service parameter too low",
    0x06090011: "subindex does not exist",
    0x06090030: "value range of parameter exceeded",
    0x06090031: "value of parameter written too high",
    0x06090032: "value of parameter written too low",
    0x06090036: "maximum value is less than minimum value",
    0x08000000: "general error",
    0x08000020: "data cannot be transferred or stored to the application",
    0x08000021: "data cannot be transferred because of local control",
    0x08000022: "data cannot be transferred in the present device state",
    0x08000023: "object dictionary not present or dynamic generation failed",
    0x060A0023: "resource not available",
    0x0F00FFC0: "device is in wrong NMT state",
    0x0F00FFBF: "RS232 command is illegal (does not exist)",
    0x0F00FFBE: "password is incorrect",
    0x0F00FFBC: "device is not in service mode",
    0x0F00FFB9: "wrong CAN ID",
}

DEVICE_ERRORS = {
    0x0000: "no error",
    0x1000: "generic error",
    0x2310: "overcurrent",
    0x3210: "overvoltage",
    0x3220: "undervoltage",
    0x4210: "overtemperature",
    0x5113: "supply voltage (+5 V) too low",
    0x5114: "supply voltage output stage too low",
    0x6100: "internal software error",
    0x6320: "software parameter error",
    0x7320: "position sensor error",
    0x8110: "CAN overrun (objects lost)",
    0x8111: "CAN overrun",
    0x8120: "CAN passive mode",
    0x8130: "CAN life guard error",
    0x8150: "CAN transmit COB-ID collision",
    0x81FD: "CAN bus off",
    0x81FE: "CAN Rx queue overrun",
    0x81FF: "CAN Tx queue overrun",
    0x8210: "CAN PDO length error",
    0x8611: "following error",
    0xFF01: "Hall sensor error",
    0xFF02: "index processing error",
    0xFF03: "encoder resolution error",
    0xFF04: "Hall sensor not found",
    0xFF06: "negative limit switch error",
    0xFF07: "positive limit switch error",
    0xFF08: "Hall angle detection error",
    0xFF09: "software position limit error",
    0xFF0A: "position sensor breach",
    0xFF0B: "system overloaded",
    0xFF0C: "interpolated position mode error",
    0xFF0D: "auto tuning identification error",
}


def describe_abort(code: int) -> str:
    return ABORT_CODES.get(code, "unknown abort code")


def describe_device_error(code: int) -> str:
    return DEVICE_ERRORS.get(code, "unknown device error code")
