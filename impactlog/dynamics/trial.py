"""Derived signals of a whole trial (``derived/com``, ``derived/zmp_multibody``, ``derived/zmp_ft``,
margins) on its joint clock, as store Signals."""

from __future__ import annotations

import numpy as np

from impactlog import names
from impactlog.contacts import trial_base
from impactlog.dynamics.centroidal import com, zmp_multibody
from impactlog.dynamics.contact import CONTACT_FZ_N, zmp_from_wrenches
from impactlog.dynamics.support import support_polygon, zmp_margin
from impactlog.robot.model import RobotModel
from impactlog.robot.trial_samples import trial_on_robot_clock

# --- whole trials ---------------------------------------------------------------------------------------
DERIVED_PREFIX = "derived/"


def trial_dynamics(
    robot: RobotModel,
    trial,
    *,
    joints: str = "q",
    cutoff_hz: float | None = None,
    foot: str = "rsole",
    fz_min: float = CONTACT_FZ_N,
    floor_z: float = 0.0,
) -> list:
    """Derived signals of a whole trial, on its joint clock, named ``derived/<quantity>``.

    ``derived/com`` and ``derived/gcom`` (x y z), ``derived/zmp_multibody`` (from q, with logged dq when
    on the same clock, else differentiated, low-passed at ``cutoff_hz`` when given; base from the
    ``base`` signal, else :func:`impactlog.contacts.trial_base`'s estimate from the soles' contacts:
    feet-flat on the sole it stands on for a motion that never leaves double support, ``foot`` unused),
    ``derived/margin_multibody``; with foot wrenches also ``derived/zmp_ft`` and ``derived/margin_ft``.
    Margins are against the support polygon by force contact when wrenches exist, by sole height
    otherwise. Add them with ``trial.with_signals(...)``.

    Returns:
        list of :class:`~impactlog.store.Signal`.
    """
    # here, not at the top: the store loads pandas and pyarrow (1.0-1.7 s here, measured with -X importtime),
    # which the array functions above (the benchmarks, the simulator) never need
    from impactlog.store import Signal

    inp = trial_on_robot_clock(robot, trial, joints=joints)
    t_s = (inp.t_ns - inp.t_ns[0]) / names.NS_PER_S
    frame = "world"

    def sig(name: str, values: np.ndarray, columns, kind: str, note: str) -> Signal:
        return Signal(
            DERIVED_PREFIX + name, inp.t_ns, np.ascontiguousarray(values, dtype=np.float64), tuple(columns),
            unit="m", frame=frame, kind=kind, attrs={"source": joints, "method": note},
        )  # fmt: skip

    base = inp.base
    estimate = ""
    if base is None:  # no base signal: the one rule (impactlog.contacts), stated in the method
        tb = trial_base(robot, trial, inp.t_ns, inp.q)
        base = tb.given
        if not tb.flat:
            estimate = tb.note
        else:
            foot = tb.foot  # feet-flat on the sole the motion stands on
    c = com(robot, inp.q, base, foot=foot)
    g = c.copy()
    g[:, 2] = 0.0
    how = f"dq {'logged' if inp.dq is not None else 'differentiated'}"
    how += f", low-pass {cutoff_hz} Hz" if cutoff_hz else ""
    if estimate:
        how += f", {estimate}"
    else:
        how += ", base from signal" if base is not None else f", feet-flat on {foot}"
    zmp = zmp_multibody(robot, t_s, inp.q, base, dq=inp.dq, foot=foot, cutoff_hz=cutoff_hz, floor_z=floor_z)
    poly = support_polygon(robot, inp.q, base, inp.wrenches or None, fz_min=fz_min, floor_z=floor_z, foot=foot)
    out = [
        sig("com", c, names.XYZ, names.KIND_POINT, "kinematics"),
        sig("gcom", g, names.XYZ, names.KIND_POINT, "kinematics"),
        sig("zmp_multibody", zmp, names.XYZ, names.KIND_POINT, how),
        sig("margin_multibody", zmp_margin(zmp, poly)[:, None], ("margin",), names.KIND_SCALAR, how),
    ]
    if inp.wrenches:
        zft = zmp_from_wrenches(robot, inp.q, base, inp.wrenches, fz_min=fz_min, floor_z=floor_z, foot=foot)
        feet = "+".join(inp.wrenches)
        out.append(sig("zmp_ft", zft, names.XYZ, names.KIND_POINT, f"F/T {feet}"))
        out.append(sig("margin_ft", zmp_margin(zft, poly)[:, None], ("margin",), names.KIND_SCALAR, f"F/T {feet}"))
    return out
