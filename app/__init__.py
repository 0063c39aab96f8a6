"""propwatch: propeller damage detection from multirotor flight logs."""
