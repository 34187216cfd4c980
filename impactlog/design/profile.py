"""Joint trajectory profiles: the velocity-domain impact profile, rest-to-rest and swing-back quintics.

The impact profile (REFERENCE §2) is planned in the velocity domain, per joint. The joint velocity
rises from its initial value ``dq_s`` (zero acceleration) to the impact velocity ``dq_f`` along a cubic
in ``[0, ti]`` and stays at ``dq_f`` in ``[ti, tf]``, so the acceleration at impact is zero:

    dq(t) = dq_s + (dq_f - dq_s) (3 (t/ti)^2 - 2 (t/ti)^3),   0 <= t < ti
    dq(t) = dq_f,                                            ti <= t <= tf

The rise integrates to ``(dq_s + dq_f) ti / 2``; the displacement ``dq_total = qf - qs`` then fixes

    ti = 2 (tf dq_f - (qf - qs)) / (dq_f - dq_s)        (with dq_s = 0: 2 (tf dq_f - (qf - qs)) / dq_f)

A solution needs ``0 < ti <= tf``. The published paper prints the denominator as ``tf``; integrating
the profile shows that it must be the velocity change (tests check the displacement to 1e-9).

Everything here is vectorised: times are an array (n,), joints an array (m,); outputs are (n, m).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypedDict, Unpack

import numpy as np

from impactlog.errors import DesignError

Triple = tuple[np.ndarray, np.ndarray, np.ndarray]
ZERO_VELOCITY_TOL = 1e-9
"""|dq_f| at or below this [rad/s] means "no impact velocity": the joint moves rest-to-rest."""


def _names(names: Sequence[str] | None, m: int) -> tuple[str, ...]:
    if names is None:
        return tuple(f"joint{j}" for j in range(m))
    out = tuple(names)
    if len(out) != m:
        raise DesignError(f"expected {m} joint names, found {len(out)}")
    return out


def _vec(x: float | Sequence[float] | np.ndarray, m: int, what: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(m, float(a))
    if a.shape != (m,):
        raise DesignError(f"{what}: expected {m} values (one per joint), found shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DesignError(f"{what}: values must be finite, found {a.tolist()}")
    return a


def _times(t_s: float | Sequence[float] | np.ndarray) -> np.ndarray:
    return np.atleast_1d(np.asarray(t_s, dtype=np.float64))


# --- quintic polynomials --------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Quintic:
    """Per-joint quintic polynomials on ``[0, duration_s]`` meeting position, velocity and acceleration
    at both ends (times are clamped to the interval: the joint holds its end state outside).

    Attributes:
        coefficients: (6, m) coefficients c0..c5 of ``q(t) = sum c_k t^k`` [rad, rad/s, ...].
        duration_s: length of the segment [s].
        names: joint names (m,).
    """

    coefficients: np.ndarray
    duration_s: float
    names: tuple[str, ...]

    def evaluate(self, t_s: float | Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position [rad], velocity [rad/s] and acceleration [rad/s^2] at times ``t_s`` [s], each (n, m).

        Before 0 the joint holds its start position; after the end it holds the end position with
        zero velocity and acceleration if the end state is at rest, else it is clamped to the end state.
        """
        t = np.clip(_times(t_s), 0.0, self.duration_s)[:, None]
        c = self.coefficients
        q = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
        dq = c[1] + t * (2 * c[2] + t * (3 * c[3] + t * (4 * c[4] + t * 5 * c[5])))
        ddq = 2 * c[2] + t * (6 * c[3] + t * (12 * c[4] + t * 20 * c[5]))
        return q, dq, ddq


def quintic(
    q0: float | Sequence[float] | np.ndarray,
    q1: float | Sequence[float] | np.ndarray,
    duration_s: float,
    *,
    dq0: float | Sequence[float] | np.ndarray = 0.0,
    ddq0: float | Sequence[float] | np.ndarray = 0.0,
    dq1: float | Sequence[float] | np.ndarray = 0.0,
    ddq1: float | Sequence[float] | np.ndarray = 0.0,
    names: Sequence[str] | None = None,
) -> Quintic:
    """The quintic from ``(q0, dq0, ddq0)`` at 0 to ``(q1, dq1, ddq1)`` at ``duration_s``.

    With all velocities and accelerations zero this is the minimum-jerk rest-to-rest motion
    ``q0 + (q1 - q0)(10 s^3 - 15 s^4 + 6 s^5)``, ``s = t / duration_s``.

    Args:
        q0: start positions [rad] (m,) or a scalar.
        q1: end positions [rad].
        duration_s: segment duration [s], > 0.
        dq0: start velocities [rad/s].
        ddq0: start accelerations [rad/s^2].
        dq1: end velocities [rad/s].
        ddq1: end accelerations [rad/s^2].
        names: joint names, for messages.
    """
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise DesignError(f"quintic segment: duration must be > 0 s, found {duration_s}")
    a0 = np.atleast_1d(np.asarray(q0, dtype=np.float64))
    m = a0.shape[0]
    p0 = _vec(a0, m, "start positions")
    p1 = _vec(q1, m, "end positions")
    v0, v1 = _vec(dq0, m, "start velocities"), _vec(dq1, m, "end velocities")
    c0, c1 = _vec(ddq0, m, "start accelerations"), _vec(ddq1, m, "end accelerations")
    T = float(duration_s)
    h = p1 - p0
    coef = np.empty((6, m))
    coef[0] = p0
    coef[1] = v0
    coef[2] = c0 / 2
    coef[3] = (20 * h - (8 * v1 + 12 * v0) * T - (3 * c0 - c1) * T**2) / (2 * T**3)
    coef[4] = (-30 * h + (14 * v1 + 16 * v0) * T + (3 * c0 - 2 * c1) * T**2) / (2 * T**4)
    coef[5] = (12 * h - 6 * (v1 + v0) * T + (c1 - c0) * T**2) / (2 * T**5)
    return Quintic(coef, T, _names(names, m))


def rest_to_rest(
    q0: float | Sequence[float] | np.ndarray,
    q1: float | Sequence[float] | np.ndarray,
    duration_s: float,
    *,
    names: Sequence[str] | None = None,
) -> Quintic:
    """Minimum-jerk rest-to-rest motion from ``q0`` to ``q1`` [rad] in ``duration_s`` [s]."""
    return quintic(q0, q1, duration_s, names=names)


def swing_back(
    q_impact: float | Sequence[float] | np.ndarray,
    q_end: float | Sequence[float] | np.ndarray,
    duration_s: float,
    *,
    dq_start: float | Sequence[float] | np.ndarray = 0.0,
    ddq_start: float | Sequence[float] | np.ndarray = 0.0,
    names: Sequence[str] | None = None,
) -> Quintic:
    """Swing-back from the impact posture to ``q_end``, ending at rest with zero acceleration.

    Args:
        q_impact: posture at impact [rad].
        q_end: posture to return to [rad].
        duration_s: swing-back duration [s].
        dq_start: joint velocity the swing-back starts with [rad/s]: zero (the original tool's
            assumption, a velocity jump at impact), the impact velocity (no jump when nothing is hit),
            or the measured post-impact velocity.
        ddq_start: starting acceleration [rad/s^2] (the impact profile ends with zero).
        names: joint names.
    """
    return quintic(q_impact, q_end, duration_s, dq0=dq_start, ddq0=ddq_start, names=names)


# --- the velocity-domain impact profile -----------------------------------------------------------


@dataclass(frozen=True)
class JointFeasibility:
    """Feasibility of one joint's impact profile.

    Attributes:
        name: joint name.
        displacement: ``qf - qs`` [rad].
        dq_final: impact velocity [rad/s].
        t_rise_s: rise time ``ti`` [s] (nan for a rest-to-rest joint).
        feasible: ``0 < ti <= tf``.
        message: empty if feasible, else what is wrong, with the numbers and what to change.
    """

    name: str
    displacement: float
    dq_final: float
    t_rise_s: float
    feasible: bool
    message: str


def rise_time(
    displacement: np.ndarray, dq_final: np.ndarray, duration_s: float, dq_start: np.ndarray | float = 0.0
) -> np.ndarray:
    """Rise time ``ti = 2 (tf dq_f - dq_total) / (dq_f - dq_s)`` [s] per joint (inf where dq_f == dq_s)."""
    d = np.asarray(displacement, dtype=np.float64)
    vf = np.asarray(dq_final, dtype=np.float64)
    vs = np.broadcast_to(np.asarray(dq_start, dtype=np.float64), vf.shape)
    num = 2.0 * (duration_s * vf - d)
    den = vf - vs
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den != 0, num / np.where(den != 0, den, 1.0), np.inf)


def check_impact_feasibility(
    q_start: Sequence[float] | np.ndarray,
    q_final: Sequence[float] | np.ndarray,
    dq_final: Sequence[float] | np.ndarray,
    duration_s: float,
    *,
    dq_start: float | Sequence[float] | np.ndarray = 0.0,
    names: Sequence[str] | None = None,
    zero_velocity_tol: float = ZERO_VELOCITY_TOL,
) -> list[JointFeasibility]:
    """Per-joint feasibility of the impact profile (``0 < ti <= tf``), with advice when it fails.

    With ``dq_s = 0`` the condition is ``tf/2 <= (qf - qs)/dq_f < tf``: the joint must cover its
    displacement in between half and all of what it would at constant impact velocity. A joint whose
    impact velocity is zero (``|dq_f| <= zero_velocity_tol``) moves rest-to-rest and is always feasible.
    """
    qs = np.atleast_1d(np.asarray(q_start, dtype=np.float64))
    m = qs.shape[0]
    qf = _vec(q_final, m, "impact positions")
    vf = _vec(dq_final, m, "impact velocities")
    vs = _vec(dq_start, m, "start velocities")
    nm = _names(names, m)
    tf = float(duration_s)
    if not (np.isfinite(tf) and tf > 0):
        raise DesignError(f"impact profile: travel time tf must be > 0 s, found {duration_s}")
    d = qf - qs
    ti = rise_time(d, vf, tf, vs)
    out: list[JointFeasibility] = []
    for j in range(m):
        if abs(vf[j]) <= zero_velocity_tol and abs(vs[j]) <= zero_velocity_tol:
            out.append(JointFeasibility(nm[j], float(d[j]), float(vf[j]), float("nan"), True, ""))
            continue
        ok = bool(0.0 < ti[j] <= tf * (1.0 + 1e-12))  # ti == tf up to rounding is the band's edge
        if ok:
            ti[j] = min(ti[j], tf)
        msg = ""
        if not ok:
            msg = _advice(nm[j], float(d[j]), float(vf[j]), float(vs[j]), tf, float(ti[j]))
        out.append(JointFeasibility(nm[j], float(d[j]), float(vf[j]), float(ti[j]), ok, msg))
    return out


def _advice(name: str, d: float, vf: float, vs: float, tf: float, ti: float) -> str:
    """What is wrong with one joint's impact profile and what to change."""
    deg = np.degrees
    head = (
        f"joint {name}: rise time ti = 2 (tf dq_f - dq)/(dq_f - dq_s) = {ti:.4g} s "
        f"is outside (0, tf = {tf:g}] s "
        f"(displacement dq = {d:+.4f} rad = {deg(d):+.2f} deg, impact velocity dq_f = {vf:+.4f} rad/s"
        + (f", start velocity {vs:+.4f} rad/s" if vs else "")
        + ")"
    )
    lo, hi = (vs + vf) * tf / 2.0, vf * tf  # displacement band (ti = tf .. ti -> 0)
    band = f"the displacement must lie in [{min(lo, hi):+.4f}, {max(lo, hi):+.4f}] rad for this dq_f and tf"
    if vf == 0.0:
        return f"{head}: the joint must stop at impact but starts moving; {band}"
    if d * vf <= 0.0 and vs == 0.0:
        what = (
            "the joint does not move but must reach a non-zero impact velocity"
            if d == 0.0
            else "the displacement and the impact velocity have opposite signs"
        )
        return (
            f"{head}: {what}; {band}: change the initial or the impact posture so that this joint "
            f"moves {'forward' if vf > 0 else 'backward'} by {abs(lo):.4f}..{abs(hi):.4f} rad, "
            f"or make its impact velocity zero"
        )
    if ti > tf:  # too little displacement for dq_f and tf
        tf_max = 2.0 * d / (vs + vf)
        vf_max = 2.0 * d / tf - vs
        return (
            f"{head}: the displacement is too small to reach dq_f in tf; {band}: shorten tf to at most "
            f"{tf_max:.4g} s, lower |dq_f| to at most {abs(vf_max):.4f} rad/s, or move the initial posture "
            f"back so that the joint travels at least {abs(lo):.4f} rad"
        )
    # ti <= 0: too much displacement for dq_f and tf
    tf_min = d / vf
    return (
        f"{head}: the displacement is too large to cover at |dq_f| within tf; {band}: lengthen tf to more "
        f"than {tf_min:.4g} s, raise |dq_f| above {abs(d / tf):.4f} rad/s, or bring the initial posture "
        f"closer so that the joint travels less than {abs(hi):.4f} rad"
    )


@dataclass(frozen=True, eq=False)
class ImpactProfile:
    """Velocity-domain impact profiles of m joints over ``[0, duration_s]``.

    Joints with an impact velocity follow the rise/constant profile; the others (``dq_final == 0``)
    move rest-to-rest (minimum jerk), so that every joint starts at rest and ends at its impact
    position with zero acceleration.

    Attributes:
        q_start: (m,) start positions [rad].
        q_final: (m,) positions at impact [rad].
        dq_final: (m,) velocities at impact [rad/s].
        dq_start: (m,) start velocities [rad/s] (usually zero).
        duration_s: travel time tf [s].
        t_rise_s: (m,) rise time ti [s]; nan for rest-to-rest joints.
        names: joint names.
    """

    q_start: np.ndarray
    q_final: np.ndarray
    dq_final: np.ndarray
    dq_start: np.ndarray
    duration_s: float
    t_rise_s: np.ndarray
    names: tuple[str, ...]

    @property
    def impact_joints(self) -> np.ndarray:
        """(m,) bool: joints that follow the rise/constant profile."""
        return np.isfinite(self.t_rise_s)

    def evaluate(self, t_s: float | Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position [rad], velocity [rad/s], acceleration [rad/s^2] at times ``t_s`` [s], each (n, m).

        Times are clamped to ``[0, tf]``.
        """
        t = np.clip(_times(t_s), 0.0, self.duration_s)[:, None]
        imp = self.impact_joints
        ti = np.where(imp, self.t_rise_s, 1.0)[None, :]
        vs, vf = self.dq_start[None, :], self.dq_final[None, :]
        dv = vf - vs
        rising = t < ti
        s = np.minimum(t / ti, 1.0)
        # rise: dq = vs + dv (3 s^2 - 2 s^3); q = qs + vs t + dv ti (s^3 - s^4 / 2); ddq = dv 6 s (1 - s) / ti
        q_rise = self.q_start + vs * t + dv * ti * (s**3 - 0.5 * s**4)
        q_ti = self.q_start + vs * ti + dv * ti * 0.5
        q = np.where(rising, q_rise, q_ti + vf * (t - ti))
        dq = np.where(rising, vs + dv * (3 * s**2 - 2 * s**3), vf)
        ddq = np.where(rising, dv * 6.0 * s * (1.0 - s) / ti, 0.0)
        if not np.all(imp):
            rr = rest_to_rest(self.q_start, self.q_final, self.duration_s)
            q_r, dq_r, ddq_r = rr.evaluate(t[:, 0])
            q = np.where(imp, q, q_r)
            dq = np.where(imp, dq, dq_r)
            ddq = np.where(imp, ddq, ddq_r)
        return q, dq, ddq


class FeasibilityOptions(TypedDict, total=False):
    """The optional keywords of :func:`check_impact_feasibility`, which :func:`impact_profile` takes too.

    Args:
        dq_start: (m,) or scalar starting velocity [rad/s] (the starting acceleration is zero; default 0).
        names: joint names for messages (default ``j0, j1, ...``).
        zero_velocity_tol: |dq_f| at or below this [rad/s] is taken as zero (default ``ZERO_VELOCITY_TOL``).
    """

    dq_start: float | Sequence[float] | np.ndarray
    names: Sequence[str] | None
    zero_velocity_tol: float


def impact_profile(
    q_start: Sequence[float] | np.ndarray,
    q_final: Sequence[float] | np.ndarray,
    dq_final: Sequence[float] | np.ndarray,
    duration_s: float,
    **options: Unpack[FeasibilityOptions],
) -> ImpactProfile:
    """The velocity-domain impact profile of each joint; raises DesignError if a joint is infeasible.

    Args:
        q_start: (m,) joint positions at the start of the segment [rad].
        q_final: (m,) joint positions at impact [rad].
        dq_final: (m,) joint velocities at impact [rad/s]; zero for joints that move rest-to-rest.
        duration_s: travel time tf [s].
        options: ``dq_start``, ``names``, ``zero_velocity_tol`` (:class:`FeasibilityOptions`), as for
            :func:`check_impact_feasibility`.

    Raises:
        DesignError: listing every infeasible joint with its numbers and what to change.
    """
    report = check_impact_feasibility(q_start, q_final, dq_final, duration_s, **options)
    dq_start, names = options.get("dq_start", 0.0), options.get("names")
    bad = [r.message for r in report if not r.feasible]
    if bad:
        raise DesignError(
            f"impact profile infeasible for {len(bad)} joint(s) "
            f"(tf = {duration_s:g} s; needs 0 < ti <= tf):\n  " + "\n  ".join(bad)
        )
    qs = np.atleast_1d(np.asarray(q_start, dtype=np.float64))
    m = qs.shape[0]
    vf = _vec(dq_final, m, "impact velocities")
    vs = _vec(dq_start, m, "start velocities")
    rest = np.array([not np.isfinite(r.t_rise_s) for r in report])
    vf = np.where(rest, 0.0, vf)
    vs = np.where(rest, 0.0, vs)
    ti = np.array([r.t_rise_s for r in report])
    return ImpactProfile(
        q_start=qs.copy(),
        q_final=_vec(q_final, m, "impact positions"),
        dq_final=vf,
        dq_start=vs,
        duration_s=float(duration_s),
        t_rise_s=ti,
        names=_names(names, m),
    )
