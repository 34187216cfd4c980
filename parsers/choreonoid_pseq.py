"""Choreonoid PoseSeq ``.pseq`` (the key poses Choreonoid's choreography tool saves): read into a designed
trial, interpolated as Choreonoid interpolates them.

The file (``PoseSeq::save``, YAML): ``type: PoseSeq``, ``targetBody``, and ``refs``, a list of
``{time, maxTransitionTime?, refer: {type: Pose, joints: [ids], q: [rad], spJoints?: [ids],
ikLinks?: [{name, index, translation, rotation (row-major 3x3), isBaseLink?, isTouching?,
isStationaryPoint?, isSlave?}], zmp?: [x, y, z], isZmpStationaryPoint?}}``. ``PronunSymbol`` refs
(lip sync) carry no pose and are skipped with a note.

**Interpolation** (a port of ``PoseSeqInterpolator.cpp``, Choreonoid 2.x, MIT; ``_interpolate`` below),
for each joint, for the ZMP and for each IK link's x y z roll pitch yaw, over the key poses that key it:

1. *Stationary points*: a joint key listed in ``spJoints``, a link key ``isStationaryPoint`` or
   ``isTouching``, a ZMP key ``isZmpStationaryPoint``; and, for joints, every key at which the motion
   reverses (the sign of q_k - q_{k-1} changes or is zero; q_{-1} = 0, as Choreonoid starts from 0).
2. *Transitions*: a key with ``maxTransitionTime`` T whose previous key is more than T earlier gets a
   copy of the previous key at time - T (the joint holds, then moves in T), both stationary.
3. *Velocities*: 0 at stationary points; elsewhere the mean of the two neighbouring slopes
   ((dy0/dt0 + dy1/dt1) / 2), or 0 when either step is under 1e-3 or they differ in sign.
   Roll/pitch/yaw keys are unwrapped to within pi of the previous key first.
4. *Segments*: between consecutive keys a cubic Hermite polynomial with those end velocities
   (Choreonoid's ``CUBIC_CONNECTION``: after step 3 every key is an end point, so its spline branch
   never runs); keys less than 1e-6 s apart give a step. Before the first key the first value, after
   the last key the last value.

Sampling: as Choreonoid's ``PoseProviderToBodyMotionConverter`` at its default frame rate (the time
bar's 1000 fps): frames 0 .. int(1000 * last key time), a joint never keyed is 0. Out: ``q`` (joints
by index, named from the robot), ``base`` (the root link, ``index`` 0, when keyed), ``link/<name>``
(the other IK links' interpolated poses, world frame) and ``zmp_ref``.

**IK links between the keys** (``PoseSeqInterpolator``'s IK): the joints on the path from the base
(the root link) to each other IK link (a leg: waist to ankle) are solved at every frame so that the
link is on its interpolated pose (``impactlog.robot.link_ik.solve_links``: damped Newton on Pinocchio's
frame Jacobian, warm-started from the previous frame; the keyed joints interpolated are the first
guess, and are Choreonoid's at the keys). This needs the body's robot model (``robot=`` a RobotModel or
a model path, its joints in the file's order) and a keyed root link; without them the keyed joints
stay interpolated and a warning says why. Not done: Choreonoid's optional balancer, auto-ZMP and
step-adjustment modes.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from impactlog.parsers._common import NS_PER_S, JointNaming, warn
from impactlog.parsers.choreonoid import read_yaml_file

from impactlog import names
from impactlog.errors import ParseError
from impactlog.spatial import matrix_to_quat, rpy_to_matrix
from impactlog.store import Signal, Trial

FRAME_RATE = 1000  # Choreonoid's TimeBar default frame rate [fps]
#: a longer sequence is refused (1 h at 1000 fps is 3.6 M frames per joint)
MAX_DURATION_S = 3600.0
#: joint ids above this are refused (Choreonoid bodies have tens of joints)
MAX_JOINTS = 10_000
_EPS = 1.0e-6  # Choreonoid's zero-length segment [s]


@dataclass
class _Key:
    """One key of one interpolated quantity (a joint, the ZMP or an IK link)."""

    x: float  # time [s]
    y: np.ndarray  # value(s)
    end: bool  # a stationary point (velocity 0)
    yp: np.ndarray = field(default_factory=lambda: np.zeros(0))


def _append(keys: list[_Key], key: _Key, transition: float) -> None:
    """``appendSample``: the previous key repeated at time - ``transition`` when it is further back."""
    if keys and transition > 0.0 and key.x - keys[-1].x > transition:
        keys[-1].end = True
        keys.append(_Key(key.x - transition, keys[-1].y.copy(), True))
    keys.append(key)


def _velocities(keys: list[_Key], angular_from: int) -> None:
    """``usePredeterminedVelocities``: end velocities of every key (dims >= ``angular_from`` unwrapped)."""
    for s in keys:
        s.yp = np.zeros_like(s.y)
    for k, s in enumerate(keys):
        prev = keys[k - 1] if k > 0 else s
        nxt = keys[k + 1] if k + 1 < len(keys) else s
        for i in range(angular_from, s.y.size):  # for rotation over 180 deg
            y0, y = s.y[i], nxt.y[i]
            if abs(y - y0) > math.pi:
                p0 = math.floor(y0 / (2 * math.pi)) * 2 * math.pi
                p = math.floor(y / (2 * math.pi)) * 2 * math.pi
                y = y - p + p0
                if y > y0 + math.pi:
                    y -= 2 * math.pi
                elif y < y0 - math.pi:
                    y += 2 * math.pi
                nxt.y[i] = y
        if not s.end:
            dt0, dt1 = s.x - prev.x, nxt.x - s.x
            for i in range(s.y.size):
                dy0, dy1 = s.y[i] - prev.y[i], nxt.y[i] - s.y[i]
                if abs(dy0) < 1e-3 or abs(dy1) < 1e-3 or dy0 * dy1 <= 0.0:
                    s.yp[i] = 0.0
                else:
                    s.yp[i] = (dy0 / dt0 + dy1 / dt1) / 2.0
            s.end = True


def _interpolate(keys: list[_Key], t: np.ndarray, angular_from: int = 99) -> np.ndarray:
    """Values (len(t), dim) of the keys at times ``t`` [s], as ``PoseSeqInterpolator`` gives them."""
    _velocities(keys, angular_from)
    xs = np.array([k.x for k in keys])
    ys = np.array([k.y for k in keys])
    yps = np.array([k.yp for k in keys])
    seg = np.searchsorted(xs, t, side="right") - 1  # s0.x <= t < s1.x
    out = np.empty((t.size, ys.shape[1]))
    before, after = seg < 0, seg >= len(keys) - 1
    out[before] = ys[0]
    out[after] = ys[-1]
    mid = ~(before | after)
    s = seg[mid]
    h_all = xs[s + 1] - xs[s]
    y0, y1, v0, v1 = ys[s], ys[s + 1], yps[s], yps[s + 1]
    zero = h_all < _EPS
    hh = np.where(zero, 1.0, h_all)[:, None]
    b = 3.0 * (y1 - y0) / hh**2 - (2.0 * v0 + v1) / hh
    c = (v0 + v1) / hh**2 + 2.0 * (y0 - y1) / hh**3
    h = (t[mid] - xs[s])[:, None]
    val = y0 + v0 * h + b * h**2 + c * h**3
    out[mid] = np.where(zero[:, None], y1, val)
    return out


def rpy_from_rot(r: np.ndarray) -> np.ndarray:
    """Choreonoid's ``rpyFromRot`` (its current implementation, gimbal lock within 1e-6 rad)."""
    a = math.hypot(r[2, 1], r[2, 2])
    pitch = math.atan2(-r[2, 0], a)
    if abs(pitch) > math.pi / 2 - 1e-6:
        return np.array([math.atan2(-r[1, 2], r[1, 1]), pitch, 0.0])
    return np.array([math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])])


# --- reading ------------------------------------------------------------------------------------------
def _numbers(value: Any, n: int | None, what: str, path: Path) -> np.ndarray:
    if not isinstance(value, list) or (n is not None and len(value) != n):
        want = f"a list of {n} numbers" if n is not None else "a list of numbers"
        raise ParseError(f"{what}: expected {want}, found {_shown(value)}: {path}")
    try:
        arr = np.array([float(v) for v in value], dtype=np.float64)
    except (TypeError, ValueError):
        raise ParseError(f"{what}: expected numbers, found {_shown(value)}: {path}") from None
    if not np.isfinite(arr).all():
        raise ParseError(f"{what}: a value is not finite ({_shown(value)}): {path}")
    return arr


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _flag(d: dict[str, Any], key: str, what: str, path: Path) -> bool:
    v = d.get(key, False)
    if not isinstance(v, bool):
        raise ParseError(f"{what}: '{key}' must be true or false, found {_shown(v)}: {path}")
    return v


def _time(value: Any, what: str, path: Path) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        raise ParseError(f"{what}: expected a time >= 0 [s], found {_shown(value)}: {path}")
    if value > MAX_DURATION_S:
        raise ParseError(f"{what}: time {value} s is beyond the {MAX_DURATION_S:g} s a pose sequence may span: {path}")
    return float(value)


@dataclass
class _Pose:
    time: float
    transition: float
    joints: dict[int, float]
    stationary: set[int]
    links: list[dict[str, Any]]
    zmp: np.ndarray | None
    zmp_end: bool


def _pose(i: int, ref: Any, path: Path) -> _Pose | None:
    where = f"refs[{i}]"
    if not isinstance(ref, dict):
        raise ParseError(f"{where}: expected a mapping with 'time' and 'refer', found {_shown(ref)}: {path}")
    t = _time(ref.get("time"), f"{where} time", path)
    where = f"refs[{i}] (time {t:g} s)"
    trans = ref.get("maxTransitionTime", 0.0)
    if isinstance(trans, bool) or not isinstance(trans, int | float) or not math.isfinite(trans) or trans < 0:
        raise ParseError(f"{where}: maxTransitionTime must be a time >= 0 [s], found {_shown(trans)}: {path}")
    refer = ref.get("refer")
    if not isinstance(refer, dict):
        raise ParseError(f"{where}: 'refer' must be a mapping (type: Pose), found {_shown(refer)}: {path}")
    kind = refer.get("type")
    if kind == "PronunSymbol":
        return None
    if kind != "Pose":
        raise ParseError(f"{where}: refer type must be Pose or PronunSymbol, found {_shown(kind)}: {path}")
    joints: dict[int, float] = {}
    if refer.get("joints") is not None:
        ids = _numbers(refer["joints"], None, f"{where} joints", path)
        if ids.size and (np.any(ids != np.round(ids)) or ids.min() < 0 or ids.max() >= MAX_JOINTS):
            raise ParseError(
                f"{where} joints: expected joint ids 0..{MAX_JOINTS - 1}, found {_shown(refer['joints'])}: {path}"
            )
        q = _numbers(refer.get("q"), ids.size, f"{where} q ({ids.size} joints)", path)
        joints = {int(j): float(v) for j, v in zip(ids.tolist(), q.tolist(), strict=True)}
    sp = refer.get("spJoints")
    stationary = {int(j) for j in _numbers(sp, None, f"{where} spJoints", path).tolist()} if sp is not None else set()
    links = []
    for k, node in enumerate(refer.get("ikLinks") or []):
        lw = f"{where} ikLinks[{k}]"
        if not isinstance(node, dict):
            raise ParseError(f"{lw}: expected a mapping, found {_shown(node)}: {path}")
        index = node.get("index")
        name = node.get("name")
        if (index is None or isinstance(index, bool) or not isinstance(index, int) or index < 0) and not name:
            raise ParseError(f"{lw}: a link needs a 'name' or an 'index' >= 0: {path}")
        p = _numbers(node.get("translation"), 3, f"{lw} translation", path)
        r = _numbers(node.get("rotation"), 9, f"{lw} rotation", path).reshape(3, 3)
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-4) or np.linalg.det(r) < 0:
            raise ParseError(f"{lw} rotation: not a rotation matrix (R R^T != I or det < 0): {path}")
        links.append(
            {
                "index": index if isinstance(index, int) and not isinstance(index, bool) else -1,
                "name": str(name) if name else f"link{index}",
                "xyzrpy": np.concatenate([p, rpy_from_rot(r)]),
                "end": _flag(node, "isStationaryPoint", lw, path) or _flag(node, "isTouching", lw, path),
                "base": _flag(node, "isBaseLink", lw, path),
            }
        )
    zmp = _numbers(refer["zmp"], 3, f"{where} zmp", path) if refer.get("zmp") is not None else None
    return _Pose(t, float(trans), joints, stationary, links, zmp, _flag(refer, "isZmpStationaryPoint", where, path))


def _solve_ik_links(
    trial: Trial,
    naming: JointNaming,
    cols: tuple[str, ...],
    link_pose: dict[str, np.ndarray],
    index_of: dict[str, int],
    others: list[str],
    path: Path,
    notes: list[str],
) -> None:
    """Choreonoid's IK between the keys: the joints from the base link to each other IK link solved so that
    the link follows its interpolated pose (``impactlog.robot.link_ik``), when the robot model, the base
    and the links are known; else the keyed joints stay interpolated, with a warning saying why."""
    model = naming.robot_model()
    why = ""
    base = next((link_pose[k] for k, i in index_of.items() if i == 0), None)
    if model is None or not hasattr(model, "frame_names"):
        why = "no robot model"
    elif tuple(model.joint_names) != cols:
        why = f"the joints are not robot {model.name}'s"
    elif base is None:
        why = "the root link (the base) is not keyed"
    else:
        missing = [k for k in others if k not in set(model.frame_names)]
        why = f"robot {model.name} has no link {', '.join(missing)}" if missing else ""
    if why:
        warn(
            notes,
            f"{path.name}: Choreonoid moves the joints between the base link and the IK links "
            f"{', '.join(others)} by inverse kinematics between the keys; {why}, so here the keyed joint "
            "angles are interpolated (equal at the keys), and the IK links' interpolated poses are link/<name>",
        )
        return
    # the IK (pinocchio, ~0.3 s) only for a PoseSeq with IK links
    from impactlog.robot.link_ik import solve_links

    assert base is not None  # why is set otherwise
    q = trial[names.Q]
    ik = solve_links(model, q.values, base, {k: link_pose[k] for k in others})
    trial.add(
        Signal.canonical(names.Q, q.t_ns, ik.q, q.columns, attrs={"interpolation": "choreonoid-pseq+ik"}),
        replace_existing=True,
    )
    worst = max(float(r.max()) for r in ik.residual.values())
    paths = "; ".join(f"{k}: {', '.join(v)}" for k, v in ik.joints.items())
    notes.append(
        f"{path.name}: between the keys the joints from the base to the IK links solved by inverse kinematics "
        f"as Choreonoid does, each link on its interpolated pose link/<name> (largest residual {worst:.1e}; {paths})"
    )


def read_pose_seq(path: str | os.PathLike[str], *, naming: JointNaming, lenient: bool = False) -> Trial:
    """Read a Choreonoid PoseSeq ``.pseq`` into a designed Trial (see the module docstring).

    Args:
        path: the file.
        naming: joint names by joint id (the pose's ``joints`` are ids of the target body).
        lenient: unused (a YAML document is read whole); accepted for the common signature.

    Returns:
        A designed Trial: ``q``, and ``base``, ``link/<name>``, ``zmp_ref`` when keyed; 1000 frames/s.

    Raises:
        ParseError: not a PoseSeq, a key that does not fit the format (names ``refs[i]``), no pose.
    """
    path = Path(path)
    doc = read_yaml_file(path)
    if not isinstance(doc, dict) or doc.get("type") != "PoseSeq":
        found = doc.get("type") if isinstance(doc, dict) else type(doc).__name__
        raise ParseError(
            f"not a Choreonoid PoseSeq: expected 'type: PoseSeq' at the top, found {_shown(found)}: {path}"
        )
    refs = doc.get("refs")
    if not isinstance(refs, list):
        raise ParseError(f"a PoseSeq needs a 'refs' list of key poses, found {_shown(refs)}: {path}")
    notes: list[str] = []
    got = [(_pose(i, r, path), i) for i, r in enumerate(refs)]
    skipped = sum(1 for p, _ in got if p is None)
    poses = [p for p, _ in sorted(((p, i) for p, i in got if p is not None), key=lambda x: (x[0].time, x[1]))]
    if skipped:
        notes.append(f"{skipped} PronunSymbol ref(s) (lip sync) carry no pose and were skipped")
    if not poses:
        raise ParseError(f"no key pose in the PoseSeq (refs: {len(refs)}, none of type Pose): {path}")
    end = poses[-1].time
    t = np.arange(int(FRAME_RATE * end) + 1) / FRAME_RATE  # static_cast<int>, as Choreonoid
    t_ns = np.arange(t.size, dtype=np.int64) * (NS_PER_S // FRAME_RATE)
    trial = Trial(role=names.ROLE_DESIGNED, robot=naming.robot, sources=[str(path)], notes=notes)
    target = doc.get("targetBody")
    trial.meta.update({"format": "choreonoid-pseq", "target_body": str(target or ""), "key_poses": len(poses)})
    trial.meta["frame_rate_hz"] = FRAME_RATE

    # joints (PoseSeqInterpolator::Impl::update: a reversal is a stationary point, q starts from 0)
    keyed = sorted({j for p in poses for j in p.joints})
    n = keyed[-1] + 1 if keyed else 0
    same_body = bool(target) and str(target).lower() == str(naming.robot).lower()
    if naming.names is not None and len(naming.names) > n and same_body:  # its last joints never keyed
        n, cols = len(naming.names), tuple(naming.names)
    else:
        cols = naming.columns(n, source=f"'{path.name}' (joint ids 0..{n - 1})", notes=notes, warned=set())
    if n:
        q = np.zeros((t.size, n))
        for j in keyed:
            keys: list[_Key] = []
            prev_q, prev_sign = 0.0, 0.0
            for p in poses:
                if j not in p.joints:
                    continue
                v = p.joints[j]
                sign = v - prev_q
                if prev_sign * sign <= 0.0 and keys:
                    keys[-1].end = True
                prev_sign, prev_q = sign, v
                _append(keys, _Key(p.time, np.array([v]), j in p.stationary), p.transition)
            q[:, j] = _interpolate(keys, t)[:, 0]
        never = [cols[j] for j in range(n) if j not in set(keyed)]
        if never:
            notes.append(f"{len(never)} joint(s) never keyed, held at 0 as Choreonoid does: {', '.join(never[:8])}")
        trial.add(Signal.canonical(names.Q, t_ns, q, cols, attrs={"interpolation": "choreonoid-pseq"}))

    # IK links (x y z roll pitch yaw, rotations unwrapped); the root link (index 0) is the base
    by_link: dict[str, list[_Key]] = {}
    index_of: dict[str, int] = {}
    for p in poses:
        for lk in p.links:
            keys = by_link.setdefault(lk["name"], [])
            index_of[lk["name"]] = lk["index"]
            same = [n for n, i in index_of.items() if i == lk["index"] and i >= 0 and n != lk["name"]]
            if same:
                raise ParseError(
                    f"key at {p.time:g} s: IK link {lk['name']!r} has index {lk['index']}, as {same[0]!r} has "
                    f"(one link under two names): {path}"
                )
            _append(keys, _Key(p.time, lk["xyzrpy"].copy(), lk["end"]), p.transition)
    link_pose: dict[str, np.ndarray] = {}
    for name, keys in by_link.items():
        xyzrpy = _interpolate(keys, t, angular_from=3)
        pose = np.hstack([xyzrpy[:, :3], matrix_to_quat(rpy_to_matrix(xyzrpy[:, 3:]))])
        link_pose[name] = pose
        sig = names.BASE if index_of[name] == 0 else f"link/{name}"
        trial.add(Signal.canonical(sig, t_ns, pose, names.POSE_COLUMNS, frame="world", attrs={"link": name}))
    others = [name for name in by_link if index_of[name] != 0]
    if others and n:
        _solve_ik_links(trial, naming, cols, link_pose, index_of, others, path, notes)
    if any(lk["base"] and lk["index"] != 0 for p in poses for lk in p.links):
        warn(notes, f"{path.name}: a key has a base link other than the root; the base is the root link's own keys")

    # ZMP
    zkeys: list[_Key] = []
    for p in poses:
        if p.zmp is not None:
            _append(zkeys, _Key(p.time, p.zmp.copy(), p.zmp_end), p.transition)
    if zkeys:
        trial.add(Signal.canonical(names.ZMP_REF, t_ns, _interpolate(zkeys, t), names.XYZ, frame="world"))
    return trial
