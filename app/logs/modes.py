"""Flight-mode numbers to names, for ArduPilot (per vehicle type) and PX4 (``vehicle_status.nav_state``)."""

from __future__ import annotations

from pymavlink import mavutil

# MAV_TYPE numbers pymavlink's tables are keyed by: 2 = quadrotor (ArduCopter), 1 = fixed wing (ArduPlane).
_ARDUPILOT_MAV_TYPE = {"copter": 2, "plane": 1, "rover": 10, "sub": 12}

PX4_NAV_STATES = {
    0: "MANUAL", 1: "ALTCTL", 2: "POSCTL", 3: "AUTO_MISSION", 4: "AUTO_LOITER", 5: "AUTO_RTL",
    10: "ACRO", 12: "DESCEND", 13: "TERMINATION", 14: "OFFBOARD", 15: "STAB", 17: "AUTO_TAKEOFF",
    18: "AUTO_LAND", 19: "AUTO_FOLLOW_TARGET", 20: "AUTO_PRECLAND", 21: "ORBIT", 22: "AUTO_VTOL_TAKEOFF",
}


def vehicle_from_firmware(firmware: str | None) -> str:
    """'copter', 'plane', 'rover' or 'sub' from a firmware string such as 'ArduCopter V4.1.3'."""
    text = (firmware or "").lower()
    for key, vehicle in (("plane", "plane"), ("rover", "rover"), ("sub", "sub")):
        if key in text:
            return vehicle
    return "copter"


def ardupilot_mode_name(number: int, vehicle: str = "copter") -> str:
    table = mavutil.mode_mapping_bynumber(_ARDUPILOT_MAV_TYPE.get(vehicle, 2)) or {}
    return str(table.get(number, f"MODE{number}"))


def px4_mode_name(nav_state: int) -> str:
    return PX4_NAV_STATES.get(nav_state, f"NAV_STATE{nav_state}")
