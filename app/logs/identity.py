"""The airframe's identity from the text an ArduPilot autopilot logs at boot (MSG / STATUSTEXT)."""

from __future__ import annotations

import re
from collections.abc import Iterable

from app.logs.model import Identity
from app.logs.modes import vehicle_from_firmware

_BANNER = re.compile(r"^(Ardu\w+|APM:\w+|Blimp|AntennaTracker) V?\d+\.\d+\S*( \([0-9a-f]+\))?")
_BOARD = re.compile(r"^(\S+) ([0-9A-F]{8}) ([0-9A-F]{8}) ([0-9A-F]{8})$")
_FRAME = re.compile(r"^Frame: (\S+)")


def identity_from_text(
    lines: Iterable[str], firmware: str | None = None, sysid: int | None = None
) -> Identity:
    """Firmware banner, board name and unique id, and frame from boot messages; first of each wins."""
    board_type = board_id = frame = None
    for line in lines:
        text = line.strip()
        if firmware is None and _BANNER.match(text):
            firmware = text
        elif board_id is None and (m := _BOARD.match(text)):
            board_type, board_id = m.group(1), "".join(m.groups()[1:])
        elif frame is None and (m := _FRAME.match(text)):
            frame = m.group(1)
    return Identity(
        autopilot="ardupilot",
        firmware=firmware,
        board_type=board_type,
        board_id=board_id,
        frame=frame,
        vehicle_type=vehicle_from_firmware(firmware),
        sysid=sysid,
    )
