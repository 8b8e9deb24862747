"""The EPOS2 objects this driver uses (EPOS2 Firmware Specification, object dictionary).

One table serves the driver (sizes and signs to decode RS232 answers, a canopen object
dictionary for the remote node) and the simulated EPOS2 (the same dictionary for its
local node), so both sides agree on every type by construction.
"""

from dataclasses import dataclass

from canopen import objectdictionary as od


@dataclass(frozen=True, slots=True)
class ObjectSpec:
    index: int
    subindex: int
    name: str
    data_type: int
    access: str

    @property
    def address(self) -> tuple[int, int]:
        return self.index, self.subindex

    @property
    def size(self) -> int:
        return od.ODVariable("", 0, 0).STRUCT_TYPES[self.data_type].size

    @property
    def signed(self) -> bool:
        return self.data_type in od.SIGNED_TYPES

    def encode(self, value: int) -> bytes:
        return value.to_bytes(self.size, "little", signed=self.signed)

    def decode(self, data: bytes) -> int:
        # RS232 answers always carry four bytes; the object is the low ``size`` of them.
        return int.from_bytes(data[: self.size], "little", signed=self.signed)


DEVICE_TYPE = ObjectSpec(0x1000, 0, "Device type", od.UNSIGNED32, "const")
ERROR_REGISTER = ObjectSpec(0x1001, 0, "Error register", od.UNSIGNED8, "ro")
ERROR_HISTORY_COUNT = ObjectSpec(0x1003, 0, "Number of errors", od.UNSIGNED8, "rw")
# Bits 16-23: the node ID of the heartbeat producer watched, bits 0-15: the time (ms)
# after its last heartbeat at which the drive acts on 0x6007; 0 switches watching off.
CONSUMER_HEARTBEAT_TIME = ObjectSpec(0x1016, 1, "Consumer heartbeat time", od.UNSIGNED32, "rw")
VENDOR_ID = ObjectSpec(0x1018, 1, "Vendor-ID", od.UNSIGNED32, "ro")
PRODUCT_CODE = ObjectSpec(0x1018, 2, "Product code", od.UNSIGNED32, "ro")
REVISION_NUMBER = ObjectSpec(0x1018, 3, "Revision number", od.UNSIGNED32, "ro")
SERIAL_NUMBER = ObjectSpec(0x1018, 4, "Serial number", od.UNSIGNED32, "ro")
# ms from a frame's first byte within which the whole frame must have arrived; a partial
# frame is dropped after it (Communication Guide, RS232 "Timeout handling").
RS232_FRAME_TIMEOUT = ObjectSpec(0x2005, 0, "RS232 frame timeout", od.UNSIGNED16, "rw")
# 0x2071: one bit per input functionality (bit = the number written to 0x2070:n).
INPUT_FUNCTIONALITIES_STATE = ObjectSpec(
    0x2071, 1, "Digital input functionalities state", od.UNSIGNED16, "ro"
)
INPUT_FUNCTIONALITIES_MASK = ObjectSpec(
    0x2071, 2, "Digital input functionalities mask", od.UNSIGNED16, "rw"
)
INPUT_FUNCTIONALITIES_POLARITY = ObjectSpec(
    0x2071, 3, "Digital input functionalities polarity", od.UNSIGNED16, "rw"
)
INPUT_FUNCTIONALITIES_EXECUTION = ObjectSpec(
    0x2071, 4, "Digital input functionalities execution mask", od.UNSIGNED16, "rw"
)
VELOCITY_MODE_SETTING = ObjectSpec(0x206B, 0, "Velocity mode setting value", od.INTEGER32, "rw")
ABORT_CONNECTION_OPTION = ObjectSpec(0x6007, 0, "Abort connection option code", od.INTEGER16, "rw")
ERROR_CODE = ObjectSpec(0x603F, 0, "Error code", od.UNSIGNED16, "ro")
CONTROLWORD = ObjectSpec(0x6040, 0, "Controlword", od.UNSIGNED16, "rw")
STATUSWORD = ObjectSpec(0x6041, 0, "Statusword", od.UNSIGNED16, "ro")
# CiA 402 0x605A: what a quick stop ends in. 1-4 stop, then switch on disabled (2: on the
# quick stop ramp); 5-8 stop and stay in quick stop active, powered and holding.
QUICK_STOP_OPTION_CODE = ObjectSpec(0x605A, 0, "Quick stop option code", od.INTEGER16, "rw")
QUICK_STOP_THEN_DISABLED = 2
MODES_OF_OPERATION = ObjectSpec(0x6060, 0, "Modes of operation", od.INTEGER8, "rw")
MODES_OF_OPERATION_DISPLAY = ObjectSpec(0x6061, 0, "Modes of operation display", od.INTEGER8, "ro")
POSITION_ACTUAL = ObjectSpec(0x6064, 0, "Position actual value", od.INTEGER32, "ro")
VELOCITY_ACTUAL = ObjectSpec(0x606C, 0, "Velocity actual value", od.INTEGER32, "ro")
TARGET_VELOCITY = ObjectSpec(0x60FF, 0, "Target velocity", od.INTEGER32, "rw")

ERROR_HISTORY_DEPTH = 5  # the EPOS2 keeps the last five errors in 0x1003:01..05
DIGITAL_INPUTS = 10  # 0x2070:01..0A; a drive with fewer inputs refuses the others


def error_history(entry: int) -> ObjectSpec:
    """0x1003:entry, newest first; the low word is the device error code."""
    return ObjectSpec(0x1003, entry, f"Standard error field {entry}", od.UNSIGNED32, "ro")


def input_configuration(number: int) -> ObjectSpec:
    """0x2070:number: which functionality (0-15, a bit of 0x2071) digital input ``number``
    drives."""
    return ObjectSpec(
        0x2070, number, f"Configuration of digital input {number}", od.UNSIGNED16, "rw"
    )


DEVICE_OBJECTS = (
    DEVICE_TYPE,
    ERROR_REGISTER,
    ERROR_HISTORY_COUNT,
    *(error_history(entry) for entry in range(1, ERROR_HISTORY_DEPTH + 1)),
    CONSUMER_HEARTBEAT_TIME,
    VENDOR_ID,
    PRODUCT_CODE,
    REVISION_NUMBER,
    SERIAL_NUMBER,
    RS232_FRAME_TIMEOUT,
    *(input_configuration(number) for number in range(1, DIGITAL_INPUTS + 1)),
    INPUT_FUNCTIONALITIES_STATE,
    INPUT_FUNCTIONALITIES_MASK,
    INPUT_FUNCTIONALITIES_POLARITY,
    INPUT_FUNCTIONALITIES_EXECUTION,
    VELOCITY_MODE_SETTING,
    ABORT_CONNECTION_OPTION,
    QUICK_STOP_OPTION_CODE,
    ERROR_CODE,
    CONTROLWORD,
    STATUSWORD,
    MODES_OF_OPERATION,
    MODES_OF_OPERATION_DISPLAY,
    POSITION_ACTUAL,
    VELOCITY_ACTUAL,
    TARGET_VELOCITY,
)

DEVICE_OBJECTS_BY_ADDRESS = {spec.address: spec for spec in DEVICE_OBJECTS}

# Objects with subindices, by index: a canopen record each.
RECORDS = {
    0x1003: "Error history",
    0x1016: "Consumer heartbeat time",
    0x1018: "Identity object",
    0x2070: "Configuration of digital inputs",
    0x2071: "Digital input functionalities",
}

RPDO_COUNT = 2
TPDO_COUNT = 2
PDO_INVALID = 1 << 31


def object_dictionary() -> od.ObjectDictionary:
    """A canopen object dictionary with the objects above and the PDO parameters."""
    dictionary = od.ObjectDictionary()
    records: dict[int, od.ODRecord] = {}
    for spec in DEVICE_OBJECTS:
        variable = _variable(spec.name, spec.index, spec.subindex, spec.data_type, spec.access)
        if spec.index in RECORDS:
            if spec.index not in records:
                records[spec.index] = od.ODRecord(RECORDS[spec.index], spec.index)
                dictionary.add_object(records[spec.index])
            records[spec.index].add_member(variable)
        else:
            dictionary.add_object(variable)
    for index, record in records.items():
        if 0 not in record.subindices:
            highest = max(record.subindices)
            record.add_member(
                _variable("Highest subindex", index, 0, od.UNSIGNED8, "const", highest)
            )
    for number in range(RPDO_COUNT):
        _add_pdo(dictionary, "RPDO", 0x1400 + number, 0x1600 + number, 0x200 + 0x100 * number)
    for number in range(TPDO_COUNT):
        _add_pdo(dictionary, "TPDO", 0x1800 + number, 0x1A00 + number, 0x180 + 0x100 * number)
    return dictionary


def _add_pdo(
    dictionary: od.ObjectDictionary, kind: str, communication: int, mapping: int, cob_base: int
) -> None:
    record = od.ODRecord(f"{kind} communication parameter", communication)
    record.add_member(_variable("Highest subindex", communication, 0, od.UNSIGNED8, "const", 2))
    # Disabled until the driver maps and enables it; node ID added by the node's owner.
    record.add_member(
        _variable("COB-ID", communication, 1, od.UNSIGNED32, "rw", PDO_INVALID | cob_base)
    )
    record.add_member(_variable("Transmission type", communication, 2, od.UNSIGNED8, "rw", 255))
    dictionary.add_object(record)
    entries = od.ODRecord(f"{kind} mapping parameter", mapping)
    entries.add_member(_variable("Number of mapped objects", mapping, 0, od.UNSIGNED8, "rw", 0))
    for entry in range(1, 9):
        entries.add_member(
            _variable(f"Mapped object {entry}", mapping, entry, od.UNSIGNED32, "rw", 0)
        )
    dictionary.add_object(entries)


def _variable(
    name: str, index: int, subindex: int, data_type: int, access: str, default: int = 0
) -> od.ODVariable:
    variable = od.ODVariable(name, index, subindex)
    variable.data_type = data_type
    variable.access_type = access
    variable.default = default
    return variable
