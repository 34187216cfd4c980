"""A Trial's arrays for the analysis, on its F/T sensor's clock: the force (in the world with a robot),
the tool velocity from the measured joints (Jacobian x filtered dq), the ZMP and the support polygon.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from impactlog import dynamics, kinematics, names
from impactlog.analysis.arrays import AnalysisParams, PolygonAt
from impactlog.analysis.filters import lowpass2, lowpass2_blocks, lowpass2_columns
from impactlog.analysis.rotations import frame_rotations
from impactlog.analysis.trial_signals import joints_as_they_are, joints_for_analysis, pick_sensor
from impactlog.analysis.velocities import FrameVelocity
from impactlog.analysis.velocities import compiled as compiled_velocity
from impactlog.analysis.zmp_polygon import support_polygon_at, support_polygons_at
from impactlog.contacts import TrialBase, map_blocks, map_stream, sample_blocks, trial_base
from impactlog.errors import AnalysisError, ImpactlogError
from impactlog.robot.model import RobotModel
from impactlog.robot.trial_samples import hold_on_clock
from impactlog.spatial import row_norms
from impactlog.store import Signal, Trial


@dataclass(frozen=True, eq=False)
class TrialArrays:
    """The arrays ``analyze_trial`` measures, on the force clock (kept for plots and events).

    Args:
        t_s: (n,) times [s].
        force: (n, 3) force [N] in ``force_frame``.
        tool_velocity: (n, 3) causally filtered tool velocity [m/s] in ``force_frame``, or None.
        tool_velocity_after: (n, 3) anti-causally filtered tool velocity, or None.
        zmp_xy: (n, 2) ZMP [m], or None.
        polygon: the support polygon at any sample (``PolygonAt``, world), or None.
        base: (n, 7) the base poses the robot quantities used (the ``base`` signal, else
            :func:`impactlog.contacts.trial_base`'s estimate, its rule in ``notes``), or None without them
            (and from ``ArraySource(lazy_base=True)``, which computes a feet-flat base only over its spans).
    """

    t_s: np.ndarray
    force: np.ndarray
    force_frame: str
    tool_velocity: np.ndarray | None = None
    tool_velocity_after: np.ndarray | None = None
    zmp_xy: np.ndarray | None = None
    polygon: PolygonAt | None = None
    tool_mass_kg: float | None = None
    speed_source: str = ""
    zmp_source: str = ""
    notes: tuple[str, ...] = ()
    tool: str = ""
    base: np.ndarray | None = None


def _lowpass_causal(x: np.ndarray, fs: float, cutoff: float, *, backward: bool = False) -> np.ndarray:
    """2nd-order Butterworth low-pass along axis 0, forward (causal) or backward in time (``analysis.filters``:
    not ``scipy.signal``, whose import is 1.1 s of a 3-s analysis)."""
    return lowpass2(x, fs, cutoff, backward=backward)


WHOLE_LOG_MIN = 50_000
"""Samples from which, once the detection has candidates, the tool velocity is computed over the whole log
(:meth:`ArraySource.fill_velocity_over_the_log`: one compiled pass, where the velocity around the impacts
alone runs over the swings run by run, most of a log with blows every few seconds)."""

BATCH_SAMPLES = 65_536
"""Samples of short runs whose per-sample kinematics go in one call (bounded copies of their rows)."""


def merge_spans(spans: Iterable[tuple[int, int]], n: int) -> list[tuple[int, int]]:
    """Sample spans ``[a, b)`` clipped to ``[0, n)``, sorted, the overlapping and touching ones merged."""
    out: list[list[int]] = []
    for a, b in sorted((max(int(a), 0), min(int(b), n)) for a, b in spans):
        if b <= a:
            continue
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(a, b) for a, b in out]


class ArraySource:
    """A Trial's analysis arrays on its F/T sensor's clock, the costly ones over chosen sample spans.

    The force (rotated into the world with a robot: the detection needs it at every sample) and the
    base are computed at once; the tool velocity and the ZMP by :meth:`fill` over the spans asked for
    (NaN elsewhere): what ``analyze_trial`` needs around the impacts of a long log, not over all of it.
    Every value equals the whole-log computation's: the joints, base, wrenches and ZMP are per-sample;
    the causal (and anti-causal) 2nd-order Butterworth filter of the joint velocities starts
    :meth:`warmup` samples before a span (after it, backwards), where its start-up transient has decayed
    below 1e-17 of the signal; the differences of ``q`` and of a measured base take one sample more.
    """

    def __init__(
        self,
        trial: Trial,
        *,
        robot: RobotModel | None = None,
        sensor: str | None = None,
        tool: str | None = None,
        params: AnalysisParams | None = None,
        lazy_base: bool = False,
    ) -> None:
        p = params or AnalysisParams()
        self.params = p
        self.trial = trial
        self.robot = robot
        sensor = pick_sensor(trial, sensor)
        w = trial[names.wrench(sensor)]
        self.t_ns = w.t_ns
        self.t = w.t_s
        self.n = int(self.t.shape[0])
        f = w.select(names.WRENCH_COLUMNS[:3]).values
        notes: list[str] = []
        frame = w.frame or sensor
        self.qf: np.ndarray | None = None
        self.base: np.ndarray | None = None  # the base poses the kinematics take (None: feet flat on `foot`)
        self.measured_base = False  # a base signal or a contact estimate with switches (not feet flat)
        self.trial_base: TrialBase | None = None
        self.foot = "rsole"
        self.tool_frame = ""
        self.mass: float | None = None
        self.speed_src = self.tool_name = ""
        self.fs = 0.0
        self._dq_sig: Signal | None = None
        self._dqf: np.ndarray | None = None
        self._velocity: FrameVelocity | None = None  # the tool's velocity loop (set up at the first fill)
        q = trial.get(names.Q)
        if robot is None:
            notes.append("no robot model: force kept in the sensor frame; tool speed and ZMP from the robot skipped")
        elif q is None:
            notes.append(f"no measured joints ('{names.Q}'): force kept in the sensor frame, no tool speed")
        else:
            self.qf = joints_as_they_are(robot, q, self.t_ns)
            if self.qf is None:
                self.qf = joints_for_analysis(robot, q, self.t_ns)
            # the base signal, else from the contacts (its rule noted): contacts.trial_base, every consumer's rule
            tb = trial_base(robot, trial, self.t_ns, self.qf, lazy_base=lazy_base)
            if tb.note:
                notes.append(tb.note)
            self.trial_base = tb
            self.base, self.foot = tb.given, tb.foot  # given None: feet flat on `foot` (twist analytic)
            self.measured_base = self.base is not None
            sensors = robot.sensors
            if sensor in sensors:
                frame = "world"  # the force is rotated below
            else:
                notes.append(
                    f"robot '{robot.name}' has no sensor '{sensor}' (it has: {', '.join(sensors)}); "
                    "force kept in the sensor frame"
                )
            self.fs = 1.0 / float(np.median(np.diff(self.t)))
            self._dq_sig = trial.get(names.DQ)
            if self._dq_sig is not None:
                # the robot's joints on the force clock already (a DataLogger set): views, not a copy per run
                self._dqf = joints_as_they_are(robot, self._dq_sig, self.t_ns)
                self.speed_src = f"jacobian x dq (low-pass {p.dq_cutoff_hz:g} Hz)"
            else:
                self.speed_src = f"jacobian x differentiated q (low-pass {p.dq_cutoff_hz:g} Hz)"
            tools = robot.tools
            if tool is not None and tool not in tools:
                raise AnalysisError(
                    f"robot '{robot.name}' has no tool '{tool}'; it has: {', '.join(tools) or '(none)'}"
                )
            tname = tool or (next(iter(tools)) if tools else None)
            if tname is None or tname not in tools:
                notes.append(
                    f"robot '{robot.name}' has no tool '{tname}' (it has: {', '.join(tools) or '(none)'}); "
                    "no tool speed"
                )
                self.speed_src = ""
            else:
                tl = tools[tname]
                self.tool_frame = tl.frame
                mass = robot.link_mass(tl.link)
                if p.tool_mass_kg is not None:
                    mass = p.tool_mass_kg
                elif mass is None:
                    notes.append(
                        f"tool '{tname}' has no mass in the robot model: energies not computed "
                        "(give AnalysisParams.tool_mass_kg / --tool-mass)"
                    )
                self.mass = mass
                self.tool_name = tname
                if frame != "world":
                    notes.append(
                        "tool velocity is in the world, force in the sensor frame: force along the motion not computed"
                    )
            if frame == "world":
                # every sample (the detection reads the world force everywhere): rotations only, compiled
                f = frame_rotations(robot, sensors[sensor].frame, self.qf, self.base, foot=self.foot, apply_to=f)
        self.force = f
        self.frame = frame
        self.sensor = sensor
        self._zmp_setup(notes)
        self.notes = notes
        has_vel = bool(self.tool_frame)
        self.vel = np.full((self.n, 3), np.nan) if has_vel else None
        self.vel_after = np.full((self.n, 3), np.nan) if has_vel else None
        self.computed = np.zeros(self.n, dtype=bool)  # the tool velocity
        self.zmp_computed = np.zeros(self.n, dtype=bool)

    def fill_velocity_over_the_log(self) -> bool:
        """Compute the tool velocity (``vel``, ``vel_after``) over the whole log at once, when that is cheaper
        than around the impacts alone: a long log (``WHOLE_LOG_MIN`` samples), feet flat, the compiled loop
        here. True when done (every sample ``computed``), else False (nothing done).

        The joint velocities are filtered over the whole log (:mod:`~impactlog.analysis.filters`, from its
        last sample backward, then from its first forward block by block), as :meth:`fill_all` does, and the
        velocity loop runs on two threads over the blocks as they are filtered.
        """
        qf = self.qf
        if (
            qf is None
            or self.vel is None
            or self.vel_after is None
            or self.measured_base
            or self.n < WHOLE_LOG_MIN
            or compiled_velocity() is None
        ):
            return False
        fv = self._velocity_loop()
        dq, cols = self._joint_rates(0, self.n)
        cut = self.params.dq_cutoff_hz
        # the backward filter over the whole log first (from its last sample), then the forward one block by
        # block, each block's velocities computed on the loop threads as the next is filtered: one filtered
        # array over the log (67 MB on a 10-min log), not two
        bwd = lowpass2_columns(dq, cols, self.fs, cut, backward=True)
        vel, vel_after = self.vel, self.vel_after

        def block(item: tuple[int, int, np.ndarray]) -> None:
            b0, b1, fwd = item
            v, va = fv(qf[b0:b1, fv.columns], [fwd, bwd[b0:b1]])
            vel[b0:b1], vel_after[b0:b1] = v[:, :3], va[:, :3]

        map_stream(block, lowpass2_blocks(dq, cols, self.fs, cut))
        self.computed[:] = True
        return True

    # --- set-up -------------------------------------------------------------------------------------
    def _kin_base(self, a: int, b: int) -> np.ndarray:
        """The base poses over samples ``[a, b)`` (feet flat: ``trial_base``'s, exactly ``base_from_feet``'s)."""
        assert self.trial_base is not None
        return self.trial_base.base_rows(a, b)

    def _zmp_setup(self, notes: list[str]) -> None:
        trial, robot = self.trial, self.robot
        self.zmp_kind = ""
        self.zmp_src = ""
        self.poly: PolygonAt | None = None
        self.zmp_xy: np.ndarray | None = None
        self._feet: dict[str, Signal] = {}
        if robot is not None and self.qf is not None:
            feet = {s: trial.get(names.wrench(s)) for s in names.FOOT_SENSORS}
            have_feet = all(v is not None for v in feet.values())
            if have_feet:
                self._feet = {
                    s: sig if sig.columns == names.WRENCH_COLUMNS else sig.select(names.WRENCH_COLUMNS)
                    for s, sig in feet.items()
                    if sig is not None
                }
            qf, base, foot = self.qf, self.base, self.foot

            def polygon_at(i: int) -> np.ndarray:
                return support_polygon_at(
                    robot,
                    qf[i : i + 1],
                    None if base is None else base[i : i + 1],
                    self._foot_wrenches(i, i + 1) if have_feet else None,
                    foot,
                )

            def polygons_at(rows: Sequence[int]) -> list[np.ndarray | ImpactlogError]:
                r = np.asarray(rows, dtype=np.int64)
                w = None
                if have_feet:  # damaged samples: 0
                    w = {s: np.nan_to_num(hold_on_clock(sig, self.t_ns[r])) for s, sig in self._feet.items()}
                return support_polygons_at(robot, qf[r], None if base is None else base[r], w, foot)

            try:
                polygon_at(0)  # fails early (no soles, no foot loaded) with the reason
                self.poly = PolygonAt(polygon_at, polygons_at)
            except ImpactlogError as exc:
                notes.append(f"no support polygon: {exc}")
            if have_feet:
                self.zmp_kind, self.zmp_src = "wrenches", "foot wrenches"
                self.zmp_xy = np.full((self.n, 2), np.nan)
                return
            zsig = trial.get(names.ZMP)
            if zsig is not None and zsig.frame in ("", "world"):
                self.zmp_kind, self.zmp_src = "signal", "zmp signal"
                self.zmp_xy = zsig.resample(self.t_ns, method="linear").values[:, :2]
                return
            self.zmp_kind, self.zmp_src = "multibody", "multibody"
            mb = dynamics.zmp_multibody(robot, self.t_ns / names.NS_PER_S, qf, base, foot=foot)
            self.zmp_xy = mb[:, :2]
            notes.append("ZMP from the multibody model (joint motion only; no foot wrenches in the log)")
            return
        zsig = trial.get(names.ZMP)
        if zsig is not None:
            if zsig.frame not in ("", "world"):
                notes.append(f"ZMP signal is in frame '{zsig.frame}', used as is (no robot to move it to the world)")
            self.zmp_kind, self.zmp_src = "signal", "zmp signal"
            self.zmp_xy = zsig.resample(self.t_ns, method="linear").values[:, :2]

    def _foot_wrenches(self, a: int, b: int) -> dict[str, np.ndarray]:
        # damaged samples: 0
        return {s: np.nan_to_num(hold_on_clock(sig, self.t_ns[a:b])) for s, sig in self._feet.items()}

    def warmup(self) -> int:
        """Samples the velocity filter runs before (after, backwards) a span to start as over the whole log."""
        cut = self.params.dq_cutoff_hz
        if not self.fs or cut <= 0 or cut >= 0.5 * self.fs:
            return 1
        # the filter's poles decay as exp(-2 pi fc sin(pi/4) / fs) per sample: 80 time constants
        return int(np.ceil(80.0 * self.fs / (2.0 * np.pi * cut * np.sin(np.pi / 4)))) + 2

    # --- the spans ----------------------------------------------------------------------------------
    def fill(self, spans: Iterable[tuple[int, int]], *, zmp: bool = True) -> None:
        """Compute the tool velocity (and, with ``zmp``, the ZMP) over ``spans`` (sample ``[a, b)``) where
        not computed yet (``computed``, ``zmp_computed``)."""
        merged = merge_spans(spans, self.n)
        self._fill(merged, self.computed, self._compute_velocity)
        if zmp:
            self._fill(merged, self.zmp_computed, self._compute_zmp)

    def fill_all(self) -> None:
        """Compute everything over the whole log."""
        self.fill([(0, self.n)])

    @staticmethod
    def _fill(
        merged: list[tuple[int, int]], done: np.ndarray, compute: Callable[[list[tuple[int, int]]], None]
    ) -> None:
        """``compute`` over the runs of ``merged`` not ``done`` yet, then marks them done: the per-sample
        quantities of many short runs in one call each (a 10-min log with 60 blows has about 360 runs: per
        run, the calls' own cost was most of the analysis), a long run alone."""
        runs: list[tuple[int, int]] = []
        for a, b in merged:
            todo = np.flatnonzero(np.diff(np.concatenate(([1], done[a:b].astype(np.int8), [1]))))
            runs.extend((a + int(r0), a + int(r1)) for r0, r1 in todo.reshape(-1, 2))
        batch: list[tuple[int, int]] = []
        size = 0
        for a, b in runs:
            if batch and size + (b - a) > BATCH_SAMPLES:
                compute(batch)
                batch, size = [], 0
            batch.append((a, b))
            size += b - a
        if batch:
            compute(batch)
        for a, b in runs:
            done[a:b] = True

    def _rows(self, runs: list[tuple[int, int]]) -> tuple[slice | np.ndarray, np.ndarray]:
        """The runs' sample rows (a slice, no copy, for one run) and their base poses."""
        if len(runs) == 1:
            return slice(*runs[0]), self._kin_base(*runs[0])
        rows = np.concatenate([np.arange(a, b) for a, b in runs])
        return rows, np.concatenate([self._kin_base(a, b) for a, b in runs])

    def _compute_zmp(self, runs: list[tuple[int, int]]) -> None:
        """The ZMP from the foot wrenches over the sample runs ``[a, b)`` (sorted, disjoint)."""
        robot, qf = self.robot, self.qf
        if robot is None or qf is None or self.zmp_kind != "wrenches" or self.zmp_xy is None:
            return
        rows, base = self._rows(runs)
        t_rows = self.t_ns[rows]
        # damaged samples: 0
        w = {s: np.nan_to_num(hold_on_clock(sig, t_rows)) for s, sig in self._feet.items()}
        self.zmp_xy[rows] = dynamics.zmp_from_wrenches(robot, qf[rows], base, w, foot=self.foot)[:, :2]

    def _velocity_loop(self) -> FrameVelocity:
        """The tool's velocity loop over the joints it reads (made once; feet flat unless the base is measured)."""
        assert self.robot is not None
        if self._velocity is None:
            feet_flat = not self.measured_base  # the kernel finds the base from the sole itself
            self._velocity = FrameVelocity(
                self.robot, self.tool_frame, feet_flat=feet_flat, foot=self.foot, compact=True
            )
        return self._velocity

    def _joint_rates(self, c0: int, c1: int) -> tuple[np.ndarray, np.ndarray]:
        """The joint velocities over samples ``[c0, c1)`` and the columns of them the tool's loop reads (in
        :attr:`FrameVelocity.columns`' order): ``dq`` on the force clock (a view of all its columns), else
        ``dq`` resampled, else ``q``'s differences (of those columns only)."""
        assert self.robot is not None and self.qf is not None
        cols = self._velocity_loop().columns
        if self._dqf is not None:
            return self._dqf[c0:c1], cols
        if self._dq_sig is not None:
            return joints_for_analysis(self.robot, self._dq_sig, self.t_ns[c0:c1]), cols
        return np.gradient(self.qf[c0:c1, cols], self.t[c0:c1], axis=0), np.arange(len(cols))

    def _compute_velocity(self, runs: list[tuple[int, int]]) -> None:
        """The tool velocity over the sample runs ``[a, b)`` (sorted, disjoint), each filtered from its own
        warm-up, the runs on two threads (one long run: its samples in two blocks): both filter directions in
        one pass of :class:`~impactlog.analysis.velocities.FrameVelocity` over the joints it reads."""
        if self.robot is None or self.qf is None or self.vel is None or self.vel_after is None:
            return
        if len(runs) == 1:
            a, b = runs[0]
            inputs = self._velocity_inputs(a, b)
            map_blocks(
                lambda b0, b1: self._velocity_rows(a, b0, b1, *inputs), sample_blocks(a, b, max(4096, -(-(b - a) // 2)))
            )
            return
        map_blocks(lambda a, b: self._velocity_rows(a, a, b, *self._velocity_inputs(a, b)), runs)

    def _velocity_inputs(
        self, a: int, b: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, list[np.ndarray] | None]:
        """The filtered joint velocities (forward and backward) of the run ``[a, b)`` in the tool's columns,
        and with a measured base its poses and filtered twists."""
        p, n = self.params, self.n
        warm = self.warmup()
        a0, b1 = max(a - warm, 0), min(b + warm, n)
        c0, c1 = max(a0 - 1, 0), min(b1 + 1, n)  # one more sample each side for the differences
        rates, cols = self._joint_rates(c0, c1)
        dq = rates[:, cols]
        fwd = _lowpass_causal(dq[a0 - c0 : b - c0], self.fs, p.dq_cutoff_hz)[a - a0 :]
        bwd = _lowpass_causal(dq[a - c0 : b1 - c0], self.fs, p.dq_cutoff_hz, backward=True)[: b - a]
        if not self.measured_base:
            return fwd, bwd, None, None
        bt = kinematics.base_twist_from_poses(self.t[c0:c1], self._kin_base(c0, c1))
        bt_fwd = _lowpass_causal(bt[a0 - c0 : b - c0], self.fs, p.dq_cutoff_hz)[a - a0 :]
        bt_bwd = _lowpass_causal(bt[a - c0 : b1 - c0], self.fs, p.dq_cutoff_hz, backward=True)[: b - a]
        return fwd, bwd, self._kin_base(a, b), [bt_fwd, bt_bwd]

    def _velocity_rows(
        self,
        a: int,
        b0: int,
        b1: int,
        fwd: np.ndarray,
        bwd: np.ndarray,
        base: np.ndarray | None,
        twists: list[np.ndarray] | None,
    ) -> None:
        """The tool velocity over samples ``[b0, b1)`` of the run from ``a`` (inputs: :meth:`_velocity_inputs`)."""
        assert (
            self._velocity is not None and self.qf is not None and self.vel is not None and self.vel_after is not None
        )
        i0, i1 = b0 - a, b1 - a
        v, v_after = self._velocity(
            self.qf[b0:b1, self._velocity.columns],
            [fwd[i0:i1], bwd[i0:i1]],
            None if base is None else base[i0:i1],
            None if twists is None else [t[i0:i1] for t in twists],
        )
        self.vel[b0:b1] = v[:, :3]
        self.vel_after[b0:b1] = v_after[:, :3]

    def arrays(self) -> TrialArrays:
        """The arrays as computed so far (NaN where the velocity and the ZMP are not)."""
        vel, vel_after = self.vel, self.vel_after
        if vel is not None and vel_after is not None and self.frame != "world":
            vel, vel_after = row_norms(vel), row_norms(vel_after)
        return TrialArrays(
            self.t,
            self.force,
            self.frame,
            vel,
            vel_after,
            self.zmp_xy,
            self.poly,
            self.mass,
            self.speed_src if vel is not None else "",
            self.zmp_src,
            tuple(self.notes),
            self.tool_name,
            None if self.trial_base is None or self.trial_base.rows is not None else self.trial_base.base,
        )


def trial_arrays(
    trial: Trial,
    *,
    robot: RobotModel | None = None,
    sensor: str | None = None,
    tool: str | None = None,
    params: AnalysisParams | None = None,
) -> TrialArrays:
    """Arrays of a Trial on its F/T sensor's clock; what needs a robot is skipped (with a note) without one."""
    src = ArraySource(trial, robot=robot, sensor=sensor, tool=tool, params=params)
    src.fill_all()
    return src.arrays()
