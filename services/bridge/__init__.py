"""Khepera II serial bridge: a real robot on the bus, over its serial line.

protocol/       the serial protocol, sans I/O: units, errors, framing, requests, replies, Connection
transport       KheperaLink: a Connection over pyserial (real port, pty, loop://, socket://)
emulator/       the firmware emulated over a pty, with a kinematic robot (``nad bridge emulate``)
loop            SerialLoop: the serial thread (commands, polls, link health) and LoopSettings
command_tracker CommandTracker: which commands to (re)write, the deadman
readings        the poll's requests and their replies as bus message fields
link_health     LinkHealth: the BridgeStatus state machine, counters and reconnect backoff
odometry        EncoderOdometry: pose from the encoder counts
node, cli, probe, __main__: ``nad-bridge`` and ``nad bridge probe|emulate``
"""
