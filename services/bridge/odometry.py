"""Encoder counters -> wheel travel (m) and a pose integrated from it (pure, no I/O).

The firmware's counters are 32-bit and wrap; deltas are taken modulo 2^32. A delta no wheel could
have travelled in the elapsed time (the robot was reset or swapped while the link was down) is
not integrated: the integrator takes the new reading as its baseline and counts a discontinuity,
so the pose never jumps by metres on a reconnect.
"""

from __future__ import annotations

from nad.bus_schemas import UNSTAMPED, Odometry
from nad.bus_schemas.robot import WHEEL_BASE, odometry_step
from nad.services.bridge.protocol import units

# a reading up to this many pulses beyond what the top speed allows is still believed (jitter
# of the reading times, one poll of latency)
_SLACK_PULSES = 200


class EncoderOdometry:
    """Dead-reckoned pose and velocity from the wheel encoders, skipping implausible jumps (counted
    as discontinuities)."""

    def __init__(
        self, wheel_base: float = WHEEL_BASE, max_speed: float = units.MAX_WHEEL_SPEED_MPS
    ):
        if wheel_base <= 0 or max_speed <= 0:
            raise ValueError("wheel_base and max_speed must be > 0")
        self.wheel_base = wheel_base
        self.max_speed = max_speed
        self.discontinuities = 0
        self._last: tuple[int, int] | None = None
        self._last_time = 0.0
        self._travel = [0.0, 0.0]
        self._pose = [0.0, 0.0, 0.0]
        self._velocity = (0.0, 0.0)

    def update(self, left_pulses: int, right_pulses: int, now: float) -> Odometry:
        """One counter reading taken at ``now`` (monotonic s) -> travel, pose and velocity."""
        if self._last is None:
            self._last, self._last_time = (left_pulses, right_pulses), now
            return self.fields()
        dt = now - self._last_time
        deltas = [
            units.wrap_counter(new - old)
            for new, old in zip((left_pulses, right_pulses), self._last, strict=True)
        ]
        self._last, self._last_time = (left_pulses, right_pulses), now
        plausible = self.max_speed * max(dt, 0.0) / units.METRES_PER_PULSE + _SLACK_PULSES
        if max(abs(d) for d in deltas) > plausible:
            self.discontinuities += 1
            self._velocity = (0.0, 0.0)
            return self.fields()
        dl, dr = (units.m_from_pulses(d) for d in deltas)
        self._travel[0] += dl
        self._travel[1] += dr
        x, y, th = self._pose
        self._pose = list(odometry_step(x, y, th, dl, dr, self.wheel_base))
        if dt > 0:
            self._velocity = ((dl + dr) / 2 / dt, (dr - dl) / self.wheel_base / dt)
        return self.fields()

    def fields(self) -> Odometry:
        x, y, th = self._pose
        return Odometry(
            header=UNSTAMPED,
            left=self._travel[0],
            right=self._travel[1],
            x=x,
            y=y,
            theta=th,
            v=self._velocity[0],
            omega=self._velocity[1],
        )
