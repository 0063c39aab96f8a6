"""Flight-mode numbers to names: ArduPilot's per vehicle type, PX4's ``vehicle_status.nav_state``."""

from __future__ import annotations

ARDUCOPTER_MODES = {
    0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL", 7: "CIRCLE",
    8: "POSITION", 9: "LAND", 10: "OF_LOITER", 11: "DRIFT", 13: "SPORT", 14: "FLIP", 15: "AUTOTUNE",
    16: "POSHOLD", 17: "BRAKE", 18: "THROW", 19: "AVOID_ADSB", 20: "GUIDED_NOGPS", 21: "SMART_RTL",
    22: "FLOWHOLD", 23: "FOLLOW", 24: "ZIGZAG", 25: "SYSTEMID", 26: "AUTOROTATE", 27: "AUTO_RTL",
    28: "TURTLE", 29: "RATE_ACRO",
}
ARDUPLANE_MODES = {
    0: "MANUAL", 1: "CIRCLE", 2: "STABILIZE", 3: "TRAINING", 4: "ACRO", 5: "FBWA", 6: "FBWB", 7: "CRUISE",
    8: "AUTOTUNE", 10: "AUTO", 11: "RTL", 12: "LOITER", 13: "TAKEOFF", 14: "AVOID_ADSB", 15: "GUIDED",
    17: "QSTABILIZE", 18: "QHOVER", 19: "QLOITER", 20: "QLAND", 21: "QRTL", 22: "QAUTOTUNE", 23: "QACRO",
    16: "INITIALISING", 24: "THERMAL", 25: "LOITERALTQLAND", 26: "AUTOLAND",
}
ARDUROVER_MODES = {
    0: "MANUAL", 1: "ACRO", 3: "STEERING", 4: "HOLD", 5: "LOITER", 6: "FOLLOW", 7: "SIMPLE", 10: "AUTO",
    11: "RTL", 12: "SMART_RTL", 15: "GUIDED",
}
_BY_VEHICLE = {"copter": ARDUCOPTER_MODES, "plane": ARDUPLANE_MODES, "rover": ARDUROVER_MODES}

PX4_NAV_STATES = {
    0: "MANUAL", 1: "ALTCTL", 2: "POSCTL", 3: "AUTO_MISSION", 4: "AUTO_LOITER", 5: "AUTO_RTL",
    10: "ACRO", 12: "DESCEND", 13: "TERMINATION", 14: "OFFBOARD", 15: "STAB", 17: "AUTO_TAKEOFF",
    18: "AUTO_LAND", 19: "AUTO_FOLLOW_TARGET", 20: "AUTO_PRECLAND", 21: "ORBIT", 22: "AUTO_VTOL_TAKEOFF",
}


# PX4 over MAVLink packs its mode into HEARTBEAT.custom_mode: main mode in bits 16-23, sub mode in 24-31
PX4_MAIN_MODES = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 5: "ACRO", 6: "OFFBOARD", 7: "STAB", 8: "RATTITUDE"}
PX4_AUTO_SUB_MODES = {
    1: "AUTO_READY", 2: "AUTO_TAKEOFF", 3: "AUTO_LOITER", 4: "AUTO_MISSION", 5: "AUTO_RTL", 6: "AUTO_LAND",
    8: "AUTO_FOLLOW_TARGET", 9: "AUTO_PRECLAND",
}
PX4_AUTO = 4


def px4_custom_mode_name(custom_mode: int) -> str:
    """The PX4 mode of a MAVLink HEARTBEAT, named like ``vehicle_status.nav_state`` names it."""
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    if main == PX4_AUTO:
        return PX4_AUTO_SUB_MODES.get(sub, f"AUTO{sub}")
    return PX4_MAIN_MODES.get(main, f"PX4_MODE{main}")


def vehicle_from_firmware(firmware: str | None) -> str:
    """'copter', 'plane', 'rover' or 'sub' from a firmware string such as 'ArduCopter V4.1.3'."""
    text = (firmware or "").lower()
    for key, vehicle in (("plane", "plane"), ("rover", "rover"), ("sub", "sub")):
        if key in text:
            return vehicle
    return "copter"


def ardupilot_mode_name(number: int, vehicle: str = "copter") -> str:
    return _BY_VEHICLE.get(vehicle, ARDUCOPTER_MODES).get(number, f"MODE{number}")


def ardupilot_mode_number(name: str, vehicle: str = "copter") -> int:
    """The number of a mode named as ``ardupilot_mode_name`` names it or as Mission Planner writes it in
    text logs ("AltHold", "Loiter"); -1 for a name the vehicle has no mode of."""
    key = name.upper().replace("_", "").replace(" ", "")
    modes = _BY_VEHICLE.get(vehicle, ARDUCOPTER_MODES)
    return next((n for n, mode in modes.items() if mode.replace("_", "") == key), -1)


def px4_mode_name(nav_state: int) -> str:
    return PX4_NAV_STATES.get(nav_state, f"NAV_STATE{nav_state}")
