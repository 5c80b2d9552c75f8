"""A Khepera II without hardware: the firmware's serial protocol answered by a model robot.

firmware    FirmwareEmulator: command bytes in, reply bytes out, driving an EmulatedRobot
fake_robot  KinematicRobot: an ideal EmulatedRobot for tests and demos without the simulator
pty_port    a pseudo-terminal pair pumping an emulator, so real clients can open a device path
emulation   EmulatedKhepera: all three together, moving in real time (``nad bridge emulate``);
            the simulator binds the firmware to its physics instead (services/sim/serial.py)
"""
