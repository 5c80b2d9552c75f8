"""Khepera II serial bridge: sans-IO protocol, unit conversions, pyserial link, firmware emulator.

Modules (each importable without the ones below it in this list):
  units       the only place with Khepera-native <-> SI conversions
  errors      every error, all derived from KheperaProtocolError
  framing     CR/LF/CRLF line splitting with a bounded buffer (shared by client and emulator)
  requests    typed commands (encode, expected reply);  replies: typed answers
  protocol    Connection: sans-IO pipelining client (bytes in, typed events out); re-exports all
  transport   KheperaLink over pyserial (real port, pty, loop://, socket://)
  firmware    FirmwareEmulator: command bytes in, reply bytes out, driving an EmulatedRobot
  pty_port    a pseudo-terminal pair pumping an emulator so real clients can open a device path
  fake_robot  KinematicRobot: an ideal EmulatedRobot for tests and demos without the simulator
"""
