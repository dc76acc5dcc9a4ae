# The SIL CAN database: message layout from the signal table's raw scalings, rendered as a DBC.
"""CAN messages between the driver, ECU and plant nodes (classic CAN, 11-bit IDs, 8 bytes).

Every signal uses the same raw scaling as the C interface
(:func:`~dyncal_gen.codegen.fixpt.io_scaling`): unsigned, little-endian (Intel),
``phys = raw * 2**-frac + offset``. Command frames (driver -> ECU and ECU ->
plant) end with a 4-bit alive counter in the high nibble of byte 6 (bits 52..55) and a CRC-8 SAE
J1850 (polynomial 0x1D, initial value 0xFF, final XOR 0xFF) over bytes 0..6 in
byte 7.

>>> hex(crc8_sae_j1850(b"123456789"))
'0x4b'
>>> [m.name for m in can_messages()][:2]
['DRIVER_DEMAND', 'ECU_COMMAND']
"""

from __future__ import annotations

from dataclasses import dataclass

from templates import render

from ..signals import SIGNALS
from .fixpt import io_scaling
from .names import check_dbc_name


@dataclass(frozen=True)
class CanSignal:
    """One signal of a message."""

    name: str
    """Canonical signal name (or ``alive_counter`` / ``crc``)."""
    start_bit: int
    """Intel start bit (LSB position)."""
    length: int
    """Bits."""
    factor: float
    """Physical per raw count."""
    offset: float
    """Physical at raw 0."""
    minimum: float
    """Physical minimum."""
    maximum: float
    """Physical maximum."""
    unit: str
    """Unit."""
    receivers: tuple[str, ...]
    """Receiving nodes."""


@dataclass(frozen=True)
class CanMessage:
    """One classic CAN frame."""

    name: str
    """Message name."""
    frame_id: int
    """11-bit identifier."""
    sender: str
    """Transmitting node."""
    signals: tuple[CanSignal, ...]
    """Signals in the frame."""
    protected: bool
    """True if the frame carries alive counter + CRC-8."""
    cycle_ms: int = 100
    """Send period."""
    comment: str = ""
    """Meaning."""


NODES = ("DRIVER", "ECU", "PLANT")
"""Bus nodes."""


def _sig(name: str, start: int, receivers: tuple[str, ...]) -> CanSignal:
    io = io_scaling(name)
    s = SIGNALS[name]
    return CanSignal(name, start, io.bits, io.scale, io.offset, s.minimum, s.maximum, s.unit, receivers)


def _e2e(receivers: tuple[str, ...]) -> tuple[CanSignal, CanSignal]:
    return (CanSignal("alive_counter", 52, 4, 1.0, 0.0, 0.0, 15.0, "", receivers),
            CanSignal("crc", 56, 8, 1.0, 0.0, 0.0, 255.0, "", receivers))


def can_messages() -> tuple[CanMessage, ...]:
    """The SIL's messages, in identifier order."""
    drv = (_sig("n_eng", 0, ("ECU", "PLANT")), _sig("tq_dem", 16, ("ECU", "PLANT")))
    cmd = tuple(_sig(a, 13 * k, ("PLANT",)) for k, a in enumerate(("m_inj", "soi", "egr_pos", "vgt_pos")))
    air = (_sig("p_boost_sp", 0, ("PLANT",)), _sig("egr_rate_sp", 13, ("PLANT",)))

    def sensors(names):
        return tuple(_sig(n, 16 * k, ("ECU",)) for k, n in enumerate(names))

    return (
        CanMessage("DRIVER_DEMAND", 0x100, "DRIVER", drv + _e2e(("ECU",)), True,
                   comment="Operating point demanded by the driver / cycle"),
        CanMessage("ECU_COMMAND", 0x200, "ECU", cmd + _e2e(("PLANT",)), True,
                   comment="Actuator commands of the ECU"),
        CanMessage("ECU_AIRPATH_SP", 0x201, "ECU", air + _e2e(("PLANT",)), True,
                   comment="Air-path set-points (air-path mode)"),
        CanMessage("PLANT_ENGINE", 0x300, "PLANT", sensors(("tq_brk", "p_boost", "egr_rate", "lambda_o")), False,
                   comment="Engine sensors"),
        CanMessage("PLANT_EMISSIONS", 0x301, "PLANT", sensors(("nox", "nox_true", "pm", "opacity")), False,
                   comment="Emission analysers"),
        CanMessage("PLANT_FUEL", 0x302, "PLANT", sensors(("mf_fuel",)), False, comment="Fuel flow meter"),
    )


def crc8_sae_j1850(data: bytes) -> int:
    """CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xor-out 0xFF), bitwise."""
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def e2e_protect(frame: bytes, counter: int) -> bytes:
    """Put the alive counter (high nibble of byte 6) and the CRC (byte 7) into an 8-byte frame.

    >>> f = e2e_protect(bytes(8), 5)
    >>> e2e_check(f), f[6] >> 4
    (True, 5)
    """
    if len(frame) != 8:
        raise ValueError("classic CAN frames of the SIL are 8 bytes")
    body = bytearray(frame)
    body[6] = (body[6] & 0x0F) | ((counter & 0x0F) << 4)
    body[7] = crc8_sae_j1850(bytes(body[:7]))
    return bytes(body)


def e2e_check(frame: bytes) -> bool:
    """True if byte 7 is the CRC-8 SAE J1850 of bytes 0..6."""
    return len(frame) == 8 and crc8_sae_j1850(bytes(frame[:7])) == frame[7]


def _num(v: float) -> str:
    return repr(float(v))


def render_dbc(banner: str) -> str:
    """DBC text of :func:`can_messages`."""
    msgs = []
    for m in can_messages():
        check_dbc_name(m.name)
        sigs = []
        for s in m.signals:
            check_dbc_name(s.name)
            sigs.append({"name": s.name, "start": s.start_bit, "length": s.length,
                         "factor": _num(s.factor), "offset": _num(s.offset),
                         "min": _num(s.minimum), "max": _num(s.maximum), "unit": s.unit,
                         "receivers": ",".join(s.receivers),
                         "comment": SIGNALS[s.name].description if s.name in SIGNALS else
                         ("4-bit alive counter, +1 per frame" if s.name == "alive_counter"
                          else "CRC-8 SAE J1850 over bytes 0..6")})
        msgs.append({"name": m.name, "id": m.frame_id, "sender": m.sender, "signals": sigs,
                     "cycle_ms": m.cycle_ms, "comment": m.comment})
    return render("dbc/dyncal.dbc.j2", banner=banner, nodes=NODES, messages=msgs)
