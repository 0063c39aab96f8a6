"""Synthetic flight logs: ArduCopter flights with healthy or damaged propellers, written as the DataFlash
logs the autopilot would write (docs/method.md, "Simulation").

    simulator.py    options -> one log (`propwatch simulate`)   fleet.py    airframes, flights, truth.json
    flight_plan.py  the pilot's flight                         physics.py  rigid-body flight, mixer, rotors
    vibration.py    the unbalanced rotor (paper eqs 3-5)       sensors.py  ArduPilot's IMU chain
    paper_model.py  the paper's eq 17                          airframe.py frames, props, IMUs, identity
    log_*.py        the messages                               dataflash_writer.py  the .bin writer
"""
