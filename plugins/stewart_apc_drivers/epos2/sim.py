"""Simulated EPOS2 peers that speak the real bytes: RS232 on a pty, CANopen on a bus.

:class:`SimulatedEpos2` is the drive: its objects, the CiA 402 state machine, a plant
behind it and the faults a test can inject. :class:`Rs232Peer` serves it on a
pseudo-terminal (the driver opens :attr:`Rs232Peer.port` with pyserial);
:class:`CanopenPeer` serves it as a canopen ``LocalNode`` on a python-can bus (the
``virtual`` interface in tests). The plant is any callable
``plant(velocity_command, dt) -> (position, velocity)`` in SI units along the leg.
"""

import os
import select
import struct
import threading
import time
import tty
from collections.abc import Callable

import canopen
from canopen.sdo import SdoAbortedError

from stewart_apc.drivers.faults import DriverFault
from stewart_apc_drivers.epos2.dictionary import (
    CONTROLWORD,
    DEVICE_OBJECTS,
    DEVICE_TYPE,
    ERROR_CODE,
    ERROR_HISTORY_COUNT,
    ERROR_HISTORY_DEPTH,
    ERROR_REGISTER,
    MODES_OF_OPERATION,
    MODES_OF_OPERATION_DISPLAY,
    POSITION_ACTUAL,
    PRODUCT_CODE,
    STATUSWORD,
    TARGET_VELOCITY,
    VELOCITY_ACTUAL,
    VELOCITY_MODE_SETTING,
    VENDOR_ID,
    error_history,
    object_dictionary,
)
from stewart_apc_drivers.epos2.frame import (
    ACK_FAIL,
    ACK_OK,
    ANSWER,
    READ_OBJECT,
    WRITE_OBJECT,
    Frame,
    body_size,
    decode_frame,
    encode_frame,
)
from stewart_apc_drivers.epos2.settings import MAXON_VENDOR_ID

Plant = Callable[[float, float], tuple[float, float]]

# Statusword of each state as the EPOS2 shows it (bit 8 is set once the current offset
# has been measured, i.e. always after boot).
SWITCH_ON_DISABLED = 0x0140
READY_TO_SWITCH_ON = 0x0121
SWITCHED_ON = 0x0123
OPERATION_ENABLED = 0x0137
QUICK_STOP_ACTIVE = 0x0117
FAULT = 0x0108

SUPPORTED_MODES = (1, 3, 6, 7, -1, -2, -3, -5, -6)  # EPOS2 Firmware Specification, 0x6060
ILLEGAL_COMMAND = 0x0F00FFBF
WRONG_NODE = 0x0F00FFB9


class IdealVelocityPlant:
    """A stiff velocity loop on a ballscrew: the leg moves at the commanded velocity."""

    def __init__(self, position: float = 0.0):
        self.position = position

    def __call__(self, velocity_command: float, dt: float) -> tuple[float, float]:
        self.position += velocity_command * dt
        return self.position, velocity_command


class ObjectAbort(Exception):
    """The simulated drive refuses an object access with this abort code."""

    def __init__(self, code: int):
        self.code = code
        super().__init__(f"abort 0x{code:08X}")


class SimulatedEpos2:
    """An EPOS2 70/10 as far as the driver can tell: objects, state machine, plant.

    Fault injection, read by the peers: ``silent`` (drop every request),
    ``reject_requests`` (answer 'F' to that many OpCodes), ``corrupt_answers`` (send that
    many answers with a bad CRC), and :meth:`trip` for a drive fault. ``setpoints`` and
    ``controlwords`` log what the drive was told, in order, for tests to check.
    """

    def __init__(
        self,
        screw_lead: float,
        encoder_counts: int,
        node_id: int = 1,
        plant: Plant | None = None,
        vendor_id: int = MAXON_VENDOR_ID,
        product_code: int = 0x20230000,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.node_id = node_id
        self.screw_lead = screw_lead
        self.encoder_counts = encoder_counts
        self.plant = plant or IdealVelocityPlant()
        self.silent = False
        self.reject_requests = 0
        self.corrupt_answers = 0
        self._clock = clock
        self._last = clock()
        self._changed = threading.Condition()
        self.setpoints: list[int] = []
        self.controlwords: list[int] = []
        self._values = {(spec.index, spec.subindex): 0 for spec in DEVICE_OBJECTS}
        self._values[key(DEVICE_TYPE)] = 0x00020192  # CiA 402, servo drive
        self._values[key(VENDOR_ID)] = vendor_id
        self._values[key(PRODUCT_CODE)] = product_code
        self._values[key(STATUSWORD)] = SWITCH_ON_DISABLED
        self._values[key(MODES_OF_OPERATION)] = 3
        self._values[key(MODES_OF_OPERATION_DISPLAY)] = 3
        self._last_controlword = 0

    def value(self, index: int, subindex: int) -> int:
        with self._changed:
            self._advance()
            if (index, subindex) not in self._values:
                raise ObjectAbort(0x06020000 if index not in _INDICES else 0x06090011)
            return self._values[(index, subindex)]

    def read(self, index: int, subindex: int) -> bytes:
        value = self.value(index, subindex)
        return _SPECS[(index, subindex)].encode(value)

    def write(self, index: int, subindex: int, data: bytes) -> None:
        with self._changed:
            self._advance()
            spec = _SPECS.get((index, subindex))
            if spec is None:
                raise ObjectAbort(0x06020000 if index not in _INDICES else 0x06090011)
            if spec.access != "rw":
                raise ObjectAbort(0x06010002)
            value = spec.decode(data.ljust(spec.size, b"\0"))
            if spec == CONTROLWORD:
                self._control(value)
            elif spec == MODES_OF_OPERATION:
                if value not in SUPPORTED_MODES:
                    raise ObjectAbort(0x06090030)
                self._values[key(MODES_OF_OPERATION_DISPLAY)] = value
            elif spec in (TARGET_VELOCITY, VELOCITY_MODE_SETTING) and spec == self._target():
                self.setpoints.append(value)
            elif spec == ERROR_HISTORY_COUNT:
                if value != 0:
                    raise ObjectAbort(0x06090030)
                for entry in range(1, ERROR_HISTORY_DEPTH + 1):
                    self._values[key(error_history(entry))] = 0
            self._values[(index, subindex)] = value
            self._changed.notify_all()

    def trip(self, error_code: int, error_register: int = 0x01) -> None:
        """Fault the drive: statusword fault bit, 0x603F, 0x1001 and a 0x1003 entry."""
        with self._changed:
            self._advance()
            self._values[key(STATUSWORD)] = FAULT
            self._values[key(ERROR_CODE)] = error_code
            self._values[key(ERROR_REGISTER)] = error_register
            for entry in range(ERROR_HISTORY_DEPTH, 1, -1):
                self._values[key(error_history(entry))] = self._values[
                    key(error_history(entry - 1))
                ]
            self._values[key(error_history(1))] = error_code
            count = self._values[key(ERROR_HISTORY_COUNT)]
            self._values[key(ERROR_HISTORY_COUNT)] = min(count + 1, ERROR_HISTORY_DEPTH)
            self._changed.notify_all()

    def wait_for_setpoint(self, predicate: Callable[[int], bool], timeout: float) -> bool:
        """Wait until the latest set point satisfies ``predicate``; False on timeout."""
        with self._changed:
            return self._changed.wait_for(
                lambda: bool(self.setpoints) and predicate(self.setpoints[-1]), timeout
            )

    @property
    def state_word(self) -> int:
        with self._changed:
            return self._values[key(STATUSWORD)]

    def _target(self):
        mode = self._values[key(MODES_OF_OPERATION_DISPLAY)]
        return VELOCITY_MODE_SETTING if mode == -2 else TARGET_VELOCITY

    def _control(self, word: int) -> None:
        """CiA 402 transitions driven by the controlword."""
        self.controlwords.append(word)
        status = self._values[key(STATUSWORD)]
        rising_reset = word & 0x80 and not self._last_controlword & 0x80
        self._last_controlword = word
        if status == FAULT:
            if rising_reset:
                self._values[key(STATUSWORD)] = SWITCH_ON_DISABLED
                self._values[key(ERROR_CODE)] = 0
                self._values[key(ERROR_REGISTER)] = 0
            return
        if word & 0x02 == 0:  # disable voltage
            new = SWITCH_ON_DISABLED
        elif word & 0x06 == 0x02:  # quick stop
            new = QUICK_STOP_ACTIVE if status == OPERATION_ENABLED else SWITCH_ON_DISABLED
        elif word & 0x87 == 0x06:  # shutdown
            new = READY_TO_SWITCH_ON
        elif word & 0x8F == 0x07:  # switch on, or disable operation
            new = SWITCHED_ON if status in (READY_TO_SWITCH_ON, OPERATION_ENABLED) else status
        elif word & 0x8F == 0x0F:  # enable operation
            allowed = (SWITCHED_ON, QUICK_STOP_ACTIVE, OPERATION_ENABLED)
            new = OPERATION_ENABLED if status in allowed else status
        else:
            new = status
        self._values[key(STATUSWORD)] = new

    def _advance(self) -> None:
        now = self._clock()
        dt, self._last = now - self._last, now
        enabled = self._values[key(STATUSWORD)] == OPERATION_ENABLED
        rpm = self._values[key(self._target())] if enabled else 0
        position, velocity = self.plant(rpm / 60.0 * self.screw_lead, dt)
        self._values[key(POSITION_ACTUAL)] = round(position / self.screw_lead * self.encoder_counts)
        self._values[key(VELOCITY_ACTUAL)] = round(velocity / self.screw_lead * 60.0)


def key(spec) -> tuple[int, int]:
    return spec.index, spec.subindex


_SPECS = {key(spec): spec for spec in DEVICE_OBJECTS}
_INDICES = {spec.index for spec in DEVICE_OBJECTS}


class Rs232Peer:
    """Serves a SimulatedEpos2 on the master side of a pty; the driver opens :attr:`port`."""

    def __init__(self, device: SimulatedEpos2, ack_timeout: float = 2.0):
        self.device = device
        self._ack_timeout = ack_timeout
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.port = os.ttyname(self._slave)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="epos2-rs232-peer", daemon=True)
        self._thread.start()

    def disconnect(self) -> None:
        """Pull the cable: close the master side, so the driver's next I/O fails."""
        self._stop.set()
        self._thread.join()
        os.close(self._master)
        self._master = -1

    def close(self) -> None:
        if self._master >= 0:
            self.disconnect()
        os.close(self._slave)

    def _serve(self) -> None:
        while not self._stop.is_set():
            opcode = self._read(1, timeout=0.05)
            if opcode is None:
                continue
            try:
                self._transaction(opcode[0])
            except (TimeoutError, DriverFault):
                continue  # a broken transaction: back to waiting for an OpCode
            except OSError:
                return

    def _transaction(self, opcode: int) -> None:
        device = self.device
        if device.silent:
            return
        if device.reject_requests:
            device.reject_requests -= 1
            self._send(ACK_FAIL)
            return
        self._send(ACK_OK)
        length = self._expect(1)
        body = self._expect(body_size(length[0]))
        try:
            request = decode_frame(bytes((opcode,)) + length + body)
        except DriverFault:
            self._send(ACK_FAIL)
            return
        self._send(ACK_OK)
        raw = bytearray(encode_frame(self._answer(request)))
        if device.corrupt_answers:
            device.corrupt_answers -= 1
            raw[-1] ^= 0x01
        os.write(self._master, raw[:1])
        if self._expect(1)[0] != ACK_OK:
            return
        os.write(self._master, bytes(raw[1:]))
        self._expect(1)  # the host's verdict on our CRC; a refused answer is not resent

    def _answer(self, request: Frame) -> Frame:
        if request.opcode not in (READ_OBJECT, WRITE_OBJECT) or len(request.data) < 4:
            return _answer_frame(ILLEGAL_COMMAND)
        index, subindex, node = struct.unpack_from("<HBB", request.data)
        if node not in (0, self.device.node_id):
            return _answer_frame(WRONG_NODE)
        try:
            if request.opcode == READ_OBJECT:
                return _answer_frame(0, self.device.read(index, subindex).ljust(4, b"\0"))
            self.device.write(index, subindex, request.data[4:8])
            return _answer_frame(0)
        except ObjectAbort as abort:
            return _answer_frame(abort.code)

    def _send(self, byte: int) -> None:
        os.write(self._master, bytes((byte,)))

    def _expect(self, size: int) -> bytes:
        data = self._read(size, timeout=self._ack_timeout)
        if data is None:
            raise TimeoutError
        return data

    def _read(self, size: int, timeout: float) -> bytes | None:
        data = b""
        deadline = time.monotonic() + timeout
        while len(data) < size:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or self._stop.is_set():
                return None
            ready, _, _ = select.select([self._master], [], [], min(remaining, 0.05))
            if ready:
                data += os.read(self._master, size - len(data))
        return data


def _answer_frame(code: int, value: bytes = b"") -> Frame:
    """Error-code DWORD first, then (ReadObject only) the four value bytes."""
    return Frame(ANSWER, code.to_bytes(4, "little") + value)


class CanopenPeer:
    """Serves a SimulatedEpos2 as a canopen LocalNode: SDO, NMT, RPDOs, TPDOs on SYNC."""

    def __init__(self, device: SimulatedEpos2, channel: str, interface: str = "virtual"):
        self.device = device
        self.network = canopen.Network()
        self.network.NOTIFIER_CYCLE = 0.05  # prompt shutdown; the bus is local
        self.network.connect(interface=interface, channel=channel)
        self.node = canopen.LocalNode(device.node_id, object_dictionary())
        self.network.add_node(self.node)
        self.node.add_read_callback(self._on_read)
        self.node.add_write_callback(self._on_write)
        # Route SDO requests through the silence switch.
        self.network.unsubscribe(self.node.sdo.rx_cobid, self.node.sdo.on_request)
        self.network.subscribe(self.node.sdo.rx_cobid, self._on_sdo)
        self.network.subscribe(0, self._on_nmt)
        self.network.subscribe(0x80, self._on_sync)
        for pdo in self.node.rpdo.map.values():
            pdo.add_callback(self._on_rpdo)

    def close(self) -> None:
        self.network.disconnect()

    def _on_sdo(self, can_id, data, timestamp) -> None:
        if not self.device.silent:
            self.node.sdo.on_request(can_id, data, timestamp)

    def _on_read(self, index, subindex, od):
        if (index, subindex) in _SPECS:
            try:
                return self.device.value(index, subindex)
            except ObjectAbort as abort:
                raise SdoAbortedError(abort.code) from abort
        return None

    def _on_write(self, index, subindex, od, data) -> None:
        if (index, subindex) in _SPECS:
            try:
                self.device.write(index, subindex, bytes(data))
            except ObjectAbort as abort:
                raise SdoAbortedError(abort.code) from abort

    def _on_nmt(self, can_id, data, timestamp) -> None:
        if data[0] == 0x01:  # start remote node: take up the PDO configuration written so far
            self.node.rpdo.read(from_od=False)
            self.node.tpdo.read(from_od=False)

    def _on_rpdo(self, pdo) -> None:
        if self.node.nmt.state == "OPERATIONAL":
            for variable in pdo.map:
                self.device.write(variable.index, variable.subindex, variable.get_data())

    def _on_sync(self, can_id, data, timestamp) -> None:
        if self.device.silent or self.node.nmt.state != "OPERATIONAL":
            return
        for pdo in self.node.tpdo.map.values():
            if pdo.enabled and pdo.trans_type is not None and 1 <= pdo.trans_type <= 240:
                for variable in pdo.map:
                    variable.raw = self.device.value(variable.index, variable.subindex)
                pdo.transmit()
