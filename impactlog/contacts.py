"""The floating base of a motion that has none, estimated from its contacts (walking patterns, joint logs).

A joint trajectory without a base pose (a ``.pos`` pattern without ``.waist``, Choreonoid's
``SR1WalkPattern*.seq``, a log of joint encoders only) does not say where the robot is. Keeping one
sole glued to the floor (the old "feet-flat on the right sole") makes a walking robot drag its left
foot through the floor. The rule here, stated in the note :func:`base_from_contacts` returns:

1. **Double support** is where the two soles are planted together: their relative pose (in the base
   frame) stays still (translation below :data:`PLANTED_SPEED_M_S`, rotation below
   :data:`PLANTED_TURN_RAD_S`) while the two are level with each other (height difference below
   :data:`LEVEL_M`, relative tilt below :data:`LEVEL_TILT_RAD`). Everything else is single support.
2. **The support foot of a single-support phase** is the sole the ZMP reference is in for most of
   the phase's first :data:`DECIDE_S` (``zmp_ref``, in the base frame, or in the world through a
   first estimate by rule 3), else **the lower sole** (its mean height in the base frame over that
   time). A walking step is shorter than that: the whole phase decides.
3. **The base** keeps the support sole where it is on the floor: ``base = W_support * sole_in_base^-1``.
   The first support sole (the right one when the motion starts in double support) is at its
   half-sitting place, flat on z = 0. The support **switches in double support**, to the foot that
   carries the next single-support phase, at the first sample where the ZMP reference is in that
   sole (else the middle of the double support; of its last :data:`SWITCH_S` when it is longer than
   twice that), taking that sole's pose at that sample, **flattened** (z = 0, no roll or pitch, yaw
   and x y kept). A switch with no double support before it (a flight phase, or feet never level)
   happens at the phase change, flattened too, and is counted in the note.

So every decision looks at most ``SWITCH_S + DECIDE_S`` (1.5 s) ahead: a long motion read in windows
with a longer margin (``impactlog.parsers.windows.MARGIN_S``, 2 s) gets the whole motion's base, each
window carrying the supports decided before it (:func:`trial_base`'s ``window`` and ``carry``).

A motion that never leaves double support gets exactly the feet-flat base of
:func:`impactlog.kinematics.base_from_feet` on its first sole.
"""

from __future__ import annotations

import os
import threading
from collections import deque
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from impactlog import _contacts_c, names
from impactlog.errors import ModelError
from impactlog.kinematics import _sole_home, base_from_feet, base_keeping_sole, chain_arrays, frame_pose
from impactlog.robot.trial_samples import base_on_clock, hold_on_clock
from impactlog.spatial import matrix_to_quat, quat_to_matrix, row_norms

if TYPE_CHECKING:
    from impactlog.robot import RobotModel

PLANTED_SPEED_M_S = 0.02
PLANTED_TURN_RAD_S = 0.1
LEVEL_M = 0.005
LEVEL_TILT_RAD = np.radians(2.0)
DECIDE_S = 1.0
SWITCH_S = 0.5
DECIDE_NS = int(DECIDE_S * 1e9)
SWITCH_NS = int(SWITCH_S * 1e9)

Anchor = tuple[int, str, np.ndarray | None]
"""A support sole's pose on the floor from a sample on: (sample, sole, world pose (4, 4), None for the
first support at its half-sitting place: the feet-flat base)."""


@dataclass(frozen=True, eq=False)
class ContactBase:
    """A base estimated from contacts.

    Attributes:
        base: (n, 7) ``x y z qx qy qz qw``.
        support: (n,) the sole the base is kept on at each sample.
        double: (n,) bool, double support (rule 1).
        switches: (sample, sole) of each change of support sole.
        unplanned: switches without double support before them (rule 3, last sentence).
        rule: the note stating the rule and what it found.
        anchors: per pass (``base``; ``lower``, the first estimate a world ZMP reference goes through),
            each support sole's pose on the floor from the sample it takes over (what a window hands the
            next: :func:`contact_base_of_trial`'s ``carry``).
        rows: with ``lazy_base`` and one support over the whole motion, ``base`` is empty (0, 7) and
            ``rows(a, b)`` gives its rows ``[a, b)`` (the same bits as the whole array's); else None.
    """

    base: np.ndarray
    support: np.ndarray
    double: np.ndarray
    switches: list[tuple[int, str]] = field(default_factory=list)
    unplanned: int = 0
    rule: str = ""
    anchors: dict[str, list[Anchor]] = field(default_factory=dict)
    rows: Callable[[int, int], np.ndarray] | None = None


def _runs(mask: np.ndarray) -> list[tuple[int, int, bool]]:
    """(start, stop, value) of the runs of equal values of a boolean array."""
    if mask.size == 0:
        return []
    edges = np.flatnonzero(np.diff(mask.astype(np.int8))) + 1
    starts = np.r_[0, edges]
    stops = np.r_[edges, mask.size]
    return [(int(a), int(b), bool(mask[a])) for a, b in zip(starts, stops, strict=True)]


def _inv(t: np.ndarray) -> np.ndarray:
    out = np.zeros_like(t)
    rt = np.swapaxes(t[..., :3, :3], -1, -2)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rt, t[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def _flatten(t: np.ndarray) -> np.ndarray:
    """The pose flat on the floor: z = 0, roll and pitch removed, yaw and x y kept."""
    yaw = np.arctan2(t[1, 0], t[0, 0])
    out = np.eye(4)
    out[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    out[:2, 3] = t[:2, 3]
    return out


def _inside(points_xy: np.ndarray, sole_pose: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(n,) bool: each point (n, 2) inside the sole (corners (k, 3) CCW in the sole frame, pose (n, 4, 4))."""
    world = np.einsum("nij,kj->nki", sole_pose[:, :3, :3], corners) + sole_pose[:, None, :3, 3]
    a = world[:, :, :2]
    b = np.roll(a, -1, axis=1)
    p = points_xy[:, None, :]
    cross = (b[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (p[..., 0] - a[..., 0])
    return np.all(cross >= 0, axis=1) | np.all(cross <= 0, axis=1)


COMPILED_MIN = 50_000
"""Samples from which the soles' poses come from the compiled loops (:func:`compiled_loops`: the leg
chains only, no (n, 4, 4) array over the motion); below, or without them, from
:func:`impactlog.kinematics.frame_pose` (the same poses to ~1e-15)."""

_KERNEL: list[Any] = []


def compiled_loops() -> Any:
    """The compiled pose loops (``poses relative bases rotations``): C (``impactlog._contacts_c``) when a C
    compiler works here, else numba's (``impactlog._contacts_kernel``), else None."""
    if not _KERNEL:
        kernel: Any = _contacts_c.kernel()
        if kernel is None:
            try:
                # numba: ~0.29 CPU-s after this module (load 10), only when the numba kernel runs
                from impactlog import _contacts_kernel

                kernel = _contacts_kernel
            except ImportError:  # pragma: no cover - numba is a dependency
                pass
        _KERNEL.append(kernel)
    return _KERNEL[0]


def _compiled(n: int) -> Any:
    """The compiled loops for ``n`` samples (:func:`compiled_loops`), None below :data:`COMPILED_MIN`."""
    return None if n < COMPILED_MIN else compiled_loops()


def sample_blocks(i0: int, i1: int, size: int = 1 << 16) -> list[tuple[int, int]]:
    """``[i0, i1)`` in blocks of ``size`` samples (the compiled loops run block by block)."""
    return [(b, min(i1, b + size)) for b in range(i0, i1, size)]


_POOL: dict[
    int, ThreadPoolExecutor
] = {}  # by process id: a forked worker makes its own (its parent's threads are gone)


_THREADS = "impactlog-loops"  # the loop threads' name prefix


def _pool() -> ThreadPoolExecutor:
    """The process's two loop threads (made anew in a forked worker)."""
    pid = os.getpid()
    if pid not in _POOL:
        _POOL.clear()
        _POOL[pid] = ThreadPoolExecutor(max_workers=2, thread_name_prefix=_THREADS)
    return _POOL[pid]


def _inline() -> bool:
    """Whether to run here, in order: one core, or already on a loop thread (a map inside a block would
    wait for the pool's threads, which wait for it)."""
    return (os.cpu_count() or 1) < 2 or threading.current_thread().name.startswith(_THREADS)


def map_blocks(fn: Callable[[int, int], None], blocks: list[tuple[int, int]]) -> None:
    """``fn(b0, b1)`` for every block, on two threads when there are several blocks and two cores: the
    compiled loops release the GIL (``ctypes`` calls, numba's ``nogil``) and each block writes its own rows,
    so the result is the same bits as one thread's. Called from a block (a loop thread), in order there."""
    if len(blocks) < 2 or _inline():
        for b0, b1 in blocks:
            fn(b0, b1)
        return
    for _ in _pool().map(lambda b: fn(*b), blocks):
        pass


def map_stream(fn: Callable[[Any], None], items: Iterable[Any], *, ahead: int = 2) -> None:
    """``fn(item)`` for every item of ``items`` on :func:`map_blocks`' two threads while the next items are
    made (a filter streaming forward block by block): at most ``ahead`` items wait or run at a time, so an
    item lives only from when it is made until its call ends. In order on one core or from a loop thread."""
    if _inline():
        for it in items:
            fn(it)
        return
    pool = _pool()
    pending: deque[Future[None]] = deque()
    try:
        for it in items:
            pending.append(pool.submit(fn, it))
            while len(pending) > ahead:
                pending.popleft().result()
    except BaseException:
        wait(pending)  # the calls still running end before the error goes up (they write the caller's arrays)
        raise
    for f in pending:
        f.result()


class _SolePoses:
    """The two soles' poses in the base frame (``pair``) at the samples of ``q``, asked by sample span.

    With ``kernel`` (a long motion) each span is computed when asked, along the sole's leg chain only;
    without, both soles' (n, 4, 4) poses come from :func:`impactlog.kinematics.frame_pose` once.
    """

    def __init__(self, robot: RobotModel, pair: list[Any], q: np.ndarray, kernel: Any) -> None:
        self.robot, self.q, self.kernel = robot, q, kernel
        self.names = [s.name for s in pair]
        self.frames = {s.name: s.frame for s in pair}
        if kernel is None:
            ident = np.zeros((len(q), 7))
            ident[:, 6] = 1.0
            self.full = {s.name: frame_pose(robot, s.frame, q, ident) for s in pair}
        else:
            self.chains = {s.name: chain_arrays(robot, s.frame) for s in pair}

    def at(self, sole: str, i0: int, i1: int) -> np.ndarray:
        """(i1 - i0, 4, 4) the sole's poses over samples ``[i0, i1)``."""
        if self.kernel is None:
            return self.full[sole][i0:i1]
        out = np.empty((max(0, i1 - i0), 4, 4))
        chain = self.chains[sole]
        map_blocks(
            lambda b0, b1: self.kernel.poses(self.q[b0:b1], *chain, out[b0 - i0 : b1 - i0]), sample_blocks(i0, i1)
        )
        return out

    def relative(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The second sole in the first's frame ``D``: its translation (n, 3), ``D[2, 2]`` (n,) and
        ``(trace(D_i^T D_{i-1}) - 1) / 2`` (n - 1,) between consecutive samples."""
        a, b = self.names
        if self.kernel is None:
            d = np.einsum("nij,njk->nik", _inv(self.full[a]), self.full[b])
            turn_cos = (np.einsum("nij,nij->n", d[1:, :3, :3], d[:-1, :3, :3]) - 1.0) / 2.0
            return d[:, :3, 3], d[:, 2, 2], turn_cos
        n = len(self.q)
        dp, d22, turn_cos = np.empty((n, 3)), np.empty(n), np.empty(max(0, n - 1))
        ca, cb = self.chains[a], self.chains[b]

        def block(b0: int, b1: int) -> None:
            self.kernel.relative(self.q[b0:b1], *ca, *cb, dp[b0:b1], d22[b0:b1], turn_cos[b0 : max(b0, b1 - 1)])
            if b0 > 0:  # the turn from the previous block's last sample to this one's first
                edge = np.empty(1)
                self.kernel.relative(self.q[b0 - 1 : b0 + 1], *ca, *cb, np.empty((2, 3)), np.empty(2), edge)
                turn_cos[b0 - 1] = edge[0]

        map_blocks(block, sample_blocks(0, n))
        return dp, d22, turn_cos

    def base(self, sole: str, i0: int, i1: int, world: np.ndarray | None, out: np.ndarray, offset: int = 0) -> None:
        """``out[i0 - offset:i1 - offset]`` (7 columns): the base that keeps ``sole`` at ``world`` (4, 4) over
        samples ``[i0, i1)``; None: at its half-sitting place (exactly ``kinematics.base_from_feet`` without
        the kernel)."""
        home = _sole_home(self.robot, self.frames[sole]) if world is None else world
        o0, o1 = i0 - offset, i1 - offset
        if self.kernel is not None:
            home = np.ascontiguousarray(home)
            chain = self.chains[sole]

            def block(b0: int, b1: int) -> None:
                self.kernel.bases(self.q[b0:b1], *chain, home, out[b0 - offset : b1 - offset])

            map_blocks(block, sample_blocks(i0, i1))
        elif world is None:
            out[o0:o1] = base_keeping_sole(home, self.full[sole][i0:i1])
        else:
            pose = world @ _inv(self.full[sole][i0:i1])
            out[o0:o1] = np.concatenate([pose[:, :3, 3], matrix_to_quat(pose[:, :3, :3])], axis=1)


def base_from_contacts(
    robot: RobotModel,
    t_s: np.ndarray,
    q: np.ndarray,
    *,
    zmp_ref: np.ndarray | None = None,
    zmp_frame: str = "base_link",
    history: dict[str, list[Anchor]] | None = None,
    decide_from: int = 0,
    t_ns: np.ndarray | None = None,
    lazy_base: bool = False,
) -> ContactBase:
    """The base of joint motion ``q`` (n, nj) at times ``t_s`` (n,) [s] by the module's rule.

    Args:
        zmp_ref: (n, 3) reference ZMP on the same samples, or None (the lower-sole rule).
        zmp_frame: ``zmp_ref``'s frame: ``world``, or the base link (``base_link``, ``WAIST``...).
        history: a window of a longer motion (:func:`contact_base_of_trial`'s ``carry``): the anchors the
            previous windows decided, per pass (``ContactBase.anchors``; sample indices on this window's
            samples, negative before its first). They hold before ``decide_from``; this call decides the
            switches from sample ``decide_from`` on, from its own samples (a margin after the window lets
            it see the phases that end there).
        t_ns: the same times as integers [ns] (any origin), for the rule's time spans to be exact
            whatever the origin (a window's); None: from ``t_s``.
        lazy_base: when one support holds over the whole motion (no switch), leave ``base`` empty and
            give its rows by span (``ContactBase.rows``): a long log's analysis reads them around its
            impacts only.

    Raises:
        ModelError: the robot has no soles (names what to add), or shapes that do not match.
    """
    robot.require_soles("the floating base of a motion without one")
    q = np.asarray(q, dtype=np.float64)
    t_s = np.asarray(t_s, dtype=np.float64)
    n = len(q)
    if t_s.shape != (n,):
        raise ModelError(f"t_s has {t_s.shape} samples but q has {n}; expected one time per sample")
    soles = list(robot.soles.values())
    first = robot.soles.get("rsole", soles[0])
    pair = [first, *[s for s in soles if s is not first][:1]]
    if len(pair) < 2 or (n < 2 and not history):
        base = base_from_feet(robot, q, foot=first.name)
        why = "one sole" if len(pair) < 2 else "a single sample"
        return ContactBase(
            base, np.full(n, first.name), np.zeros(n, dtype=bool), rule=f"base kept on {first.name} ({why})"
        )
    a, b = (s.name for s in pair)
    rel = _SolePoses(robot, pair, q, _compiled(n))  # soles in the base frame, by sample span
    tn = np.round(t_s * names.NS_PER_S).astype(np.int64) if t_ns is None else np.asarray(t_ns, dtype=np.int64)
    if tn.shape != (n,):
        raise ModelError(f"t_ns has {tn.shape} samples but q has {n}; expected one time per sample")
    if n < 2:
        double = np.ones(n, dtype=bool)  # one sample of a window: nothing to decide, the history holds
    else:
        dt = np.maximum(np.diff(t_s), 1e-9)
        dp, d22, turn_cos = rel.relative()  # b in a's frame
        speed = row_norms(np.diff(dp, axis=0)) / dt
        turn = np.arccos(np.clip(turn_cos, -1.0, 1.0)) / dt
        still = (speed < PLANTED_SPEED_M_S) & (turn < PLANTED_TURN_RAD_S)
        still = np.r_[still[:1], still] & np.r_[still, still[-1:]]  # a sample is still if both its steps are
        level = (np.abs(dp[:, 2]) < LEVEL_M) & (np.arccos(np.clip(d22, -1.0, 1.0)) < LEVEL_TILT_RAD)
        double = still & level

    def estimate(zmp_base: np.ndarray | None, hist: list[Anchor] | None, lazy: bool = False) -> ContactBase:
        runs = _runs(double)
        support_of: dict[int, str] = {}  # single-support run index -> its support sole
        for k, (i0, i1, dbl) in enumerate(runs):
            if dbl:
                continue
            i1 = min(i1, int(np.searchsorted(tn, tn[i0] + DECIDE_NS, side="left")))  # its first DECIDE_S
            if zmp_base is not None:
                votes = {
                    s.name: int(_inside(zmp_base[i0:i1, :2], rel.at(s.name, i0, i1), s.corners).sum()) for s in pair
                }
                if max(votes.values()) > 0:
                    support_of[k] = max(votes, key=lambda s: votes[s])
                    continue
            support_of[k] = min((a, b), key=lambda s: float(rel.at(s, i0, i1)[:, 2, 3].mean()))
        lo = decide_from if hist else 0
        kept = [h for h in hist if h[0] < lo] if hist else []
        if hist and not kept:
            kept = hist[:1]
        switch_at: list[tuple[int, str, bool]] = []  # (sample, sole, planned)
        cur = kept[-1][1] if kept else (support_of[0] if 0 in support_of else a)
        first_sole = cur
        for k, (i0, i1, dbl) in enumerate(runs):
            if i1 <= lo or (hist and not dbl and i0 < lo):
                continue  # decided by the history (a single support that started before the window goes on)
            if dbl:
                nxt = support_of.get(k + 1, cur)
                if nxt != cur:
                    if tn[i1 - 1] - tn[i0] > 2 * SWITCH_NS:  # a long double support: its last SWITCH_S
                        i0 = max(i0, int(np.searchsorted(tn, tn[i1 - 1] - SWITCH_NS, side="left")))
                    j = (i0 + i1) // 2
                    if zmp_base is not None:
                        s = robot.soles[nxt]
                        hit = np.flatnonzero(_inside(zmp_base[i0:i1, :2], rel.at(nxt, i0, i1), s.corners))
                        j = i0 + int(hit[0]) if hit.size else j
                    if j < lo:
                        continue  # this double support's switch was the history's to make
                    switch_at.append((j, nxt, True))
                    cur = nxt
            else:
                sup = support_of[k]
                if sup != cur:
                    switch_at.append((max(i0, lo), sup, False))
                    cur = sup
        anchors: list[Anchor] = list(kept) or [(0, first_sole, None)]  # None: at its half-sitting place
        for j, sole, _planned in switch_at:  # the new sole where the old support puts it, flattened
            _, old, world = anchors[-1]
            w_old = _sole_home(robot, robot.soles[old].frame) if world is None else world
            anchors.append((j, sole, _flatten(w_old @ _inv(rel.at(old, j, j + 1)[0]) @ rel.at(sole, j, j + 1)[0])))
        if lazy and len(anchors) == 1:  # one support: the base's rows when asked (the same bits)
            _, sole1, world1 = anchors[0]

            def rows(a0: int, b0: int) -> np.ndarray:
                a0, b0 = max(0, a0), min(n, b0)
                out = np.empty((max(0, b0 - a0), 7))
                if b0 > a0:
                    rel.base(sole1, a0, b0, world1, out, offset=a0)
                return out

            return ContactBase(np.empty((0, 7)), np.full(n, sole1), double, [], 0, anchors={"": anchors}, rows=rows)
        base = np.empty((n, 7))
        label = np.empty(n, dtype=object)
        starts = [max(0, h[0]) for h in anchors]
        for k, (_, sole, world) in enumerate(anchors):
            i0, i1 = (0 if k == 0 else starts[k]), (n if k + 1 == len(anchors) else starts[k + 1])
            if i1 <= i0:
                continue
            label[i0:i1] = sole
            # the first support (world None): the feet-flat base (whole motion or window)
            rel.base(sole, i0, i1, world, base)
        return ContactBase(
            base,
            label.astype(str),
            double,
            [(j, s) for j, s, _ in switch_at],
            sum(not p for *_, p in switch_at),
            anchors={"": anchors},
        )

    how = "the lower sole"
    zmp_base = None
    hist = history or {}
    first_anchors: list[Anchor] | None = None
    if zmp_ref is not None:
        z = np.asarray(zmp_ref, dtype=np.float64)
        if z.shape != (n, 3):
            raise ModelError(f"zmp_ref: expected shape ({n}, 3), found {z.shape}")
        if zmp_frame == "world":  # into the base frame through the lower-sole estimate
            first_pass = estimate(None, hist.get("lower") if history else None)
            first_anchors = first_pass.anchors[""]
            r = quat_to_matrix(first_pass.base[:, 3:])
            zmp_base = np.einsum("nji,nj->ni", r, z - first_pass.base[:, :3])
            how = "the ZMP reference (world, through a lower-sole first estimate)"
        else:
            zmp_base = z
            how = "the ZMP reference (base frame)"
    est = estimate(zmp_base, hist.get("base") if history else None, lazy_base)
    anchors = {"base": est.anchors[""]}
    if first_anchors is not None:
        anchors["lower"] = first_anchors
    phases = len([r for r in _runs(double) if r[2]])
    if history is not None:  # a window of a longer motion: the counts would differ per window
        rule = (
            "no 'base' signal: base estimated from contacts, carried across the windows: the support sole "
            f"flat on the floor, support foot from {how}, switching in double support"
        )
    else:
        rule = (
            f"no 'base' signal: base estimated from contacts ({len(est.switches)} support switches, {phases} double "
            f"support phases): the support sole flat on the floor, support foot from {how}, switching in double "
            f"support; first support {est.support[0]} at its half-sitting place"
        )
    if est.unplanned:
        rule += f"; {est.unplanned} switches without double support (the base jumps there)"
    return ContactBase(est.base, est.support, est.double, est.switches, est.unplanned, rule, anchors, est.rows)


ContactCarry = dict[str, list[tuple[int, str, np.ndarray | None]]]
"""What one window of a long motion hands the next (:func:`trial_base`'s ``carry``): per pass, the support
soles' poses on the floor and the time [ns] each takes over, up to the window's end."""


@dataclass(frozen=True, eq=False)
class TrialBase:
    """The base of a trial on one clock (:func:`trial_base`).

    Attributes:
        base: (n, 7) ``x y z qx qy qz qw``.
        foot: the sole a feet-flat base keeps still (``flat``), else the first support sole.
        flat: the trial has no ``base`` and never leaves double support: ``base`` is exactly
            :func:`impactlog.kinematics.base_from_feet` on ``foot`` (its twist analytic: pass
            :attr:`given`, None, with ``foot=`` to the kinematics and dynamics).
        note: the rule, stated for the trial's notes ("" when the trial has a ``base`` signal).
        carry: in a window (``trial_base``'s ``window``), the contact state for the next window; else None.
        rows: with ``trial_base(lazy_base=True)`` and a feet-flat estimate, ``base`` is empty and this gives
            its rows by span (:meth:`base_rows`); else None.
    """

    base: np.ndarray
    foot: str = "rsole"
    flat: bool = False
    note: str = ""
    carry: ContactCarry | None = None
    rows: Callable[[int, int], np.ndarray] | None = None

    def base_rows(self, a: int, b: int) -> np.ndarray:
        """(b - a, 7) the base over samples ``[a, b)`` (computed now when ``base`` was left empty)."""
        return self.base[a:b] if self.rows is None else self.rows(a, b)

    @property
    def given(self) -> np.ndarray | None:
        """The ``base`` argument of :mod:`impactlog.kinematics` and :mod:`impactlog.dynamics`: None for a
        feet-flat base (with ``foot=self.foot``: the same poses, the base twist analytic), else the poses."""
        return None if self.flat else self.base


def trial_base(
    robot: RobotModel,
    trial: Any,
    t_ns: np.ndarray,
    q: np.ndarray,
    *,
    window: tuple[int, int] | None = None,
    carry: ContactCarry | None = None,
    lazy_base: bool = False,
) -> TrialBase:
    """The base of ``trial`` at ``t_ns`` with joints ``q`` (n, nj) on that clock: the one rule every
    consumer (analysis, catalog, dynamics, streamer) follows.

    Its ``base`` signal when it has one (interpolated, ends held:
    :func:`impactlog.robot.trial_samples.base_on_clock`); else the estimate from the soles' contacts
    (:func:`contact_base_of_trial`, the module's rule, stated in ``note``).

    A long motion read in windows (``impactlog.parsers.windows``: each window's samples ``[lo, hi)`` with
    a margin each side) passes ``window=(lo, hi)`` and the previous window's ``TrialBase.carry``: the
    supports decided before ``lo`` hold, the window decides those from ``lo`` on, and the base is the
    whole motion's wherever every single- and double-support phase is shorter than the margin (its
    decisions then see the same samples).

    ``lazy_base`` (the whole motion only): a feet-flat estimate leaves ``base`` empty and gives its rows
    by span (``TrialBase.base_rows``), for a long log's analysis that reads them around its impacts only.

    Raises:
        ModelError: no ``base`` signal and a robot without soles (names what to add).
    """

    b = base_on_clock(trial, t_ns)
    if b is not None:
        return TrialBase(b, next(iter(robot.soles), "rsole"))
    if len(t_ns) == 0:
        robot.require_soles("the floating base of a motion without one")
        return TrialBase(np.zeros((0, 7)), "rsole" if "rsole" in robot.soles else next(iter(robot.soles)), True)
    t_ns = np.asarray(t_ns, dtype=np.int64)
    if window is None:
        est = contact_base_of_trial(robot, trial, t_ns, q, lazy_base=lazy_base)
        return TrialBase(est.base, str(est.support[0]), not est.switches, est.rule, rows=est.rows)
    history = {k: [(_index(t_ns, t), sole, w) for t, sole, w in v] for k, v in (carry or {}).items()}
    lo, hi = (int(np.searchsorted(t_ns, w, side="left")) for w in window)
    est = contact_base_of_trial(robot, trial, t_ns, q, history=history, decide_from=lo)
    out: ContactCarry = {}
    for k, anchors in est.anchors.items():
        before = [a for a in anchors if a[0] < 0][-1:]  # the support in effect at the window's first sample
        inside = [a for a in anchors if 0 <= a[0] < hi]  # decided up to the window's end (the next decides on)
        out[k] = [(int(t_ns[0]) - 1, s, w) for _, s, w in before] + [(int(t_ns[i]), s, w) for i, s, w in inside]
    return TrialBase(est.base, str(est.support[0]), False, est.rule, out)


def _index(t_ns: np.ndarray, t: int) -> int:
    """The sample of ``t_ns`` at time ``t`` (the first at or after it); -1 before the first sample."""
    return -1 if t < t_ns[0] else int(np.searchsorted(t_ns, t, side="left"))


def contact_base_of_trial(
    robot: RobotModel,
    trial: Any,
    t_ns: np.ndarray,
    q: np.ndarray,
    *,
    history: dict[str, list[Anchor]] | None = None,
    decide_from: int = 0,
    lazy_base: bool = False,
) -> ContactBase:
    """:func:`base_from_contacts` for joints ``q`` (n, nj) of ``trial`` at ``t_ns``, with the trial's
    ``zmp_ref`` (interpolated onto ``t_ns``, ends held) when it has one; ``history``, ``decide_from``,
    ``lazy_base``: as for :func:`base_from_contacts` (a window of a long motion: :func:`trial_base`)."""

    zsig = trial.get(names.ZMP_REF)
    zmp = None
    frame = "base_link"
    if zsig is not None and zsig.rows and all(c in zsig.columns for c in names.XYZ):
        zmp = hold_on_clock(zsig.select(names.XYZ), np.asarray(t_ns, dtype=np.int64))
        frame = "world" if (zsig.frame or "world") == "world" else "base_link"
    return base_from_contacts(
        robot,
        (np.asarray(t_ns, dtype=np.int64) - int(t_ns[0])) / names.NS_PER_S,
        q,
        zmp_ref=zmp,
        zmp_frame=frame,
        history=history,
        decide_from=decide_from,
        t_ns=np.asarray(t_ns, dtype=np.int64),
        lazy_base=lazy_base,
    )
