"""What a simulation run is asked for: ``SimulationOptions`` (blows, rates, the stabilizer, the swing-back
trigger, self-collision, pushes...), ``Push`` (an external wrench for a push test), and the names of what a
run records (``NAIL_DEPTH``, ``STABILIZER``, the event codes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impactlog.errors import SimulationError
from impactlog.simulate.stabilizer import CONTROL_RATE_HZ, StabilizerGains

NAIL_DEPTH = "nail_depth"
EVENT_CODES = ("blow", "impact", "designed_impact", "swing_back_start", "self_collision", "torque_saturation")
SWING_BACK_MODES = ("timed", "on_contact")
STABILIZER = "stabilizer"  # the stabilizer's state signal


@dataclass(frozen=True)
class Push:
    """An external wrench on a link (a push of the chest), constant over its duration.

    Args:
        t_s: start [s] on the run's clock (t = 0 at the start of the recording).
        duration_s: how long [s].
        force_n: force (world) at the link's centre of mass [N].
        torque_nm: torque (world) [N m].
        link: the link pushed.
    """

    t_s: float
    duration_s: float
    force_n: tuple[float, float, float]
    torque_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    link: str = "CHEST_LINK1"

    @property
    def impulse_ns(self) -> float:
        """Magnitude of the linear impulse [N s]."""
        return float(np.linalg.norm(self.force_n) * self.duration_s)


@dataclass(frozen=True)
class SimulationOptions:
    """How to run a motion.

    Args:
        blows: number of repetitions of the motion.
        rate_hz: recording rate [Hz] (hrpsys: 200); the physics step must divide its period.
        timestep_s: physics step [s].
        seed: seed of the sensor noise.
        noise: add sensor noise (F/T 0.5 N / 0.02 N m, accelerometer 0.02 m/s^2, gyro 0.002 rad/s, 1 sigma).
        settle_s: time standing in the motion's first posture before the first blow [s].
        return_s: time of the transition between two blows, from the motion's last posture to the one
            the next blow starts from (a hold when they are the same) [s].
        start_s: motion time [s] the first blow starts from (e.g. the ``impact_start`` event: start in
            the raised posture and skip the approach); the robot starts at rest in that posture.
        repeat_from_s: motion time [s] from which the blows after the first replay the motion; None:
            from the ``impact_start`` event when the motion ends in the posture it has there (a task's
            swing-back to the raised posture), else from the start.
        tail_s: time recorded after the last blow [s].
        fall_drop_m: the robot has fallen when the base drops this far below the designed base [m]
            (the start pose when the motion has no ``base``).
        fall_tilt_deg: ... or when the base tilts this far from the designed base [deg].
        zmp_outside_s: ... or when the ZMP stays on the edge of the support polygon (within ``zmp_edge_m``,
            or outside) this long [s]: the feet are tipping. (A ZMP measured by the foot sensors cannot
            leave the polygon of the contacts; a tipping foot holds it on the edge.)
        zmp_edge_m: width of that edge band [m].
        stabilizer: run the balance controller (``impactlog.simulate.stabilizer``) between the reference
            and the servos; False: the servos get the designed reference as it is.
        stabilizer_gains: its gains.
        swing_back: ``timed`` (the swing-back starts at the designed time, the original tool) or
            ``on_contact`` (when the wrist F/T sensor detects the contact; if it does not within
            ``max_extension_s`` after the designed impact, at the end of that window: a miss).
        contact_threshold_n: the detector fires when the force the hand side feels against the strike
            direction rises by more than this between two control steps (5 ms) [N].
        max_extension_s: how long the impact's constant-velocity phase may go on after the designed impact
            while waiting for the contact (``on_contact``) [s].
        follow_nail: each blow after the first aims at where the nail head is (the designed impact point
            moved by the depth driven so far, through the arm's Jacobian), as an operator re-aiming would.
        pushes: external wrenches (a push test).
        self_collision: ``contact`` (the links collide), ``report`` (their contacts are found and reported as
            events but do not act: to see where a motion passes through the robot) or ``off``; used when
            ``simulate`` builds the model (a given ``sim`` has its own).
        progress: show a tqdm progress bar.
    """

    blows: int = 1
    rate_hz: float = 200.0
    timestep_s: float = 0.001
    seed: int = 0
    noise: bool = True
    settle_s: float = 0.5
    return_s: float = 1.0
    tail_s: float = 0.5
    start_s: float = 0.0
    repeat_from_s: float | None = None
    fall_drop_m: float = 0.15
    fall_tilt_deg: float = 30.0
    zmp_outside_s: float = 0.25
    zmp_edge_m: float = 0.005
    stabilizer: bool = True
    stabilizer_gains: StabilizerGains = StabilizerGains()
    swing_back: str = "timed"
    contact_threshold_n: float = 40.0
    max_extension_s: float = 0.1
    follow_nail: bool = True
    pushes: tuple[Push, ...] = ()
    self_collision: str = "contact"
    progress: bool = False

    def __post_init__(self) -> None:
        if int(self.blows) < 1:
            raise SimulationError(f"blows must be >= 1, found {self.blows}")
        for name in ("rate_hz", "timestep_s", "fall_drop_m", "fall_tilt_deg", "zmp_outside_s"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0:
                raise SimulationError(f"{name} must be > 0, found {getattr(self, name)!r}")
        for name in ("settle_s", "return_s", "tail_s", "zmp_edge_m"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v < 0:
                raise SimulationError(f"{name} must be >= 0, found {getattr(self, name)!r}")
        if self.self_collision not in ("contact", "report", "off"):
            raise SimulationError(f"self_collision must be one of contact, report, off, found {self.self_collision!r}")
        if self.swing_back not in SWING_BACK_MODES:
            raise SimulationError(f"swing_back must be one of {', '.join(SWING_BACK_MODES)}, found {self.swing_back!r}")
        for name in ("contact_threshold_n", "max_extension_s"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v < 0:
                raise SimulationError(f"{name} must be >= 0, found {getattr(self, name)!r}")
        kc = 1.0 / (CONTROL_RATE_HZ * self.timestep_s)
        if abs(kc - round(kc)) > 1e-9 or round(kc) < 1:
            raise SimulationError(
                f"the control period 1/{CONTROL_RATE_HZ:g} Hz must be a whole number of physics steps of "
                f"{self.timestep_s:g} s"
            )
        k = 1.0 / (self.rate_hz * self.timestep_s)
        if abs(k - round(k)) > 1e-9 or round(k) < 1:
            raise SimulationError(
                f"the recording period 1/{self.rate_hz:g} Hz must be a whole number of physics steps of "
                f"{self.timestep_s:g} s; found {k:g} steps (choose e.g. --rate 200, 250, 500 or 1000)"
            )

    @property
    def steps_per_sample(self) -> int:
        """Physics steps per recorded sample."""
        return int(round(1.0 / (self.rate_hz * self.timestep_s)))

    @property
    def steps_per_control(self) -> int:
        """Physics steps per control step (the stabilizer's and the contact detector's period)."""
        return int(round(1.0 / (CONTROL_RATE_HZ * self.timestep_s)))
