"""Trials -> Rerun, column-wise: robot copies, wrenches, ZMP / GCoM / support polygon, plots, events.

Every time series goes through ``rr.send_columns`` in blocks of ``chunk_rows`` rows, on the ``time``
timeline (duration since the trial's origin) and, where the trial knows its absolute start, on the
``log_time`` timeline too. Nothing here computes physics: poses, velocities, ZMP, CoM and the support
polygon come from ``impactlog.kinematics`` and ``impactlog.dynamics``.

The robot is drawn from its URDF: the meshes once (static, by Rerun's own URDF importer), and the
kinematic tree as nested entities, one per joint (``/measured/kin/<root>/<joint>/<joint>/...``),
each carrying its joint transform (origin times joint motion; fixed joints static) per sample, on
the entity-path frames: each link's meshes are attached to their joint's entity frame, so the viewer
chains the transforms (and no frame-name strings are stored per row). Three copies can be drawn:
``measured`` (solid, with the force arrows), ``torque_model`` (see-through, with the torque arrows)
and ``designed`` (a semi-transparent ghost, hidden outside its motion). The 3-D scene is sent at most
at ``scene_rate_hz``; a simulated trial's task scene (wall, block, nail) comes from its meta. The
floor stage (GCoM, ZMPs, polygon) is computed in a worker thread while the plots are sent.

Example::

    import rerun as rr
    from impactlog import blueprints
    from impactlog.stream import stream_trials
    rec = rr.RecordingStream(blueprints.APPLICATION_ID, recording_id="run42")
    rec.save("run42.rrd", default_blueprint=blueprints.get("impact"))
    summary = stream_trials([measured, designed], recording=rec)
"""

from __future__ import annotations

import colorsys
import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import rerun as rr

from impactlog import entities as E
from impactlog import names
from impactlog.errors import ViewerError
from impactlog.store import Signal, Trial

if TYPE_CHECKING:
    from rerun.urdf import UrdfTree

    from impactlog.robot import RobotModel

DEFAULT_FORCE_SCALE = 0.001
"""Force arrow length per newton [m/N]: the weight of a 58 kg robot on one foot (~570 N) is 0.57 m."""
DEFAULT_TORQUE_SCALE = 0.02
"""Torque arrow length per newton metre [m/(N m)]: 10 N m (an ankle while standing) is 0.2 m, out of
the foot; at 0.01 the ankle arrows of a standing robot (1-10 N m) stayed inside the foot mesh."""
GHOST_RGBA = (90, 160, 255, 90)
"""Colour of the designed robot (alpha 90/255)."""
TORQUE_MODEL_RGBA = (200, 200, 200, 110)
"""Colour of the torque model: see-through, so that the torque arrows at the ankle and wrist sensors,
which sit inside the foot and forearm meshes, show."""
SCENE_RATE_HZ = 200.0
"""Default highest rate of the 3-D scene [Hz] (hrpsys' control rate; 1 kHz logs: every 5th sample)."""
PROGRESS_ROWS = 100_000
"""Trials longer than this many samples show a progress bar while streaming."""
CHUNK_ROWS = 10_000
"""Rows per ``send_columns`` block at least: the viewer loads chunks on demand, so moderate chunks open fast."""
CHUNK_BYTES = 2 << 20
"""Narrow series go in blocks of up to this many bytes (up to ``MAX_CHUNK_ROWS`` rows): Rerun's
``send_columns`` costs ~0.06 ms a call besides ~20 ns a row, while blocks of many MB make its writer
fault in fresh buffers (a 144 MB block: 7x slower than 5 MB ones)."""
MAX_CHUNK_ROWS = 200_000
EVENT_MARKER_S = 0.15
"""How long an event marker stays visible after an instantaneous event [s]."""
EVENT_MARKER_MAX_S = 0.25
"""Events up to this long (impacts) get a marker in the 3-D views; longer ones (phases) only a lane [s]."""
ZMP_CUTOFF_HZ = 15.0
"""Low-pass cutoff before differentiating measured joints for the multibody ZMP [Hz]."""

# component colours: one hue per sensor; x, y, z of its force/torque as dark, mid, light shades
SENSOR_HUES = {"rfsensor": 0.03, "lfsensor": 0.13, "rhsensor": 0.83, "lhsensor": 0.52}
AXIS_LIGHTNESS = (0.38, 0.55, 0.72)
ZMP_COLORS = {"ft": (255, 60, 60), "multibody": (255, 200, 0), "logged": (190, 120, 255), "designed": (90, 160, 255)}
GCOM_COLOR = (60, 220, 120)
POLYGON_COLOR = (240, 240, 240)
FOOTPRINT_COLOR = (150, 150, 150)
EVENT_COLOR = (255, 80, 200)


# --- results -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RobotEntities:
    """Where one robot copy lives in the recording.

    Args:
        copy: ``measured``, ``torque_model`` or ``designed``.
        links: link name -> entity path of its kinematic frame.
        visuals: link name -> entity paths of its visual geometry.
        joints: joint name -> entity path carrying its transform (movable joints only).
        rows: number of temporal transform rows per movable joint (= samples streamed).
        rgba: the override colour of the meshes (None: the URDF's colours).
    """

    copy: str
    links: Mapping[str, str]
    visuals: Mapping[str, tuple[str, ...]]
    joints: Mapping[str, str]
    rows: int
    rgba: tuple[int, int, int, int] | None


@dataclass(frozen=True)
class StreamSummary:
    """What ``stream_trials`` wrote.

    Args:
        robots: per robot copy, its entities.
        entities: every entity path that received temporal data, with its row count.
        design_offset_ns: shift applied to the designed trial to align it with the measured one.
        force_scale: force arrow scale [m/N].
        torque_scale: torque arrow scale [m/(N m)].
        notes: what was skipped or assumed, one line each.
    """

    robots: Mapping[str, RobotEntities]
    entities: Mapping[str, int]
    design_offset_ns: int | None
    force_scale: float
    torque_scale: float
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class _ArrowBatch:
    """An arrow array as a component batch (``rr.ComponentBatchLike``)."""

    array: pa.Array

    def as_arrow_array(self) -> pa.Array:
        return self.array


def _scalar_column(v: np.ndarray) -> rr.ComponentColumn:
    """The ``Scalars:scalars`` column of a (rows, m) block, one m-value batch per row: the same arrow data
    as ``rr.Scalars.columns(scalars=v)``, wrapping the float64 rows without copying them."""
    flat = np.ascontiguousarray(v, dtype=np.float64).reshape(-1)
    offsets = np.arange(0, flat.size + 1, v.shape[1], dtype=np.int32)
    return rr.ComponentColumn(rr.Scalars.descriptor_scalars(), _ArrowBatch(pa.array(flat)), offsets=offsets)


def _vec_column(descriptor: Any, v: np.ndarray, per_row: int = 1) -> rr.ComponentColumn:
    """A column of float32 d-vectors (``Translation3D``, ``Quaternion``, ``Vector3D``, ``Position3D``...)
    from a (rows * per_row, d) array, ``per_row`` instances a row: the arrow data the archetype's
    ``columns`` builds, without its per-block validation and conversion (float32, as Rerun stores them)."""
    flat = np.ascontiguousarray(v, dtype=np.float32)
    d = int(flat.shape[-1])
    values = pa.FixedSizeListArray.from_arrays(
        pa.array(flat.reshape(-1)), type=pa.list_(pa.field("item", pa.float32(), nullable=False), d)
    )
    offsets = np.arange(0, len(values) + 1, per_row, dtype=np.int32)
    return rr.ComponentColumn(descriptor, _ArrowBatch(values), offsets=offsets)


def _transform_columns(tr: np.ndarray, qu: np.ndarray) -> list[rr.ComponentColumn]:
    """``Transform3D`` translation and xyzw quaternion columns, one transform a row."""
    return [
        _vec_column(rr.Transform3D.descriptor_translation(), tr),
        _vec_column(rr.Transform3D.descriptor_quaternion(), qu),
    ]


@dataclass(frozen=True)
class _TimeSlice:
    """A block of an already converted time column (``rr.TimeColumnLike``: no per-block conversion)."""

    name: str
    times: pa.Array

    def timeline_name(self) -> str:
        return self.name

    def as_arrow_array(self) -> pa.Array:
        return self.times


@dataclass
class _Ctx:
    rec: rr.RecordingStream
    robot: RobotModel
    start_ns: int | None
    chunk_rows: int
    entities: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    bar: Any = None
    # time columns of the last few whole time arrays sent (by id; the array is kept so the id stays its own)
    _times: dict[int, tuple[np.ndarray, list[tuple[str, pa.Array]]]] = field(default_factory=dict)

    def step(self, done: str) -> None:
        """Advance the progress bar (long trials) past the stage ``done``."""
        if self.bar is not None:
            self.bar.set_postfix_str(done, refresh=False)
            self.bar.update()

    def send(self, path: str, t_ns: np.ndarray, build: Callable[..., Iterable[Any]], **arrays: Any) -> None:
        """``send_columns`` in blocks: ``build(**block)`` makes the columns of one block of rows."""
        n = int(t_ns.shape[0])
        if n == 0:
            return
        cached = self._times.get(id(t_ns))
        if cached is None or cached[0] is not t_ns:
            # the time columns of the whole array once (many entities share a clock), sliced per block
            cached = (t_ns, [(c.timeline_name(), c.as_arrow_array()) for c in self.index(t_ns)])
            while len(self._times) >= 4:  # consecutive sends share clocks; keep the memory bounded
                del self._times[next(iter(self._times))]
            self._times[id(t_ns)] = cached
        row_bytes = sum(v.nbytes // max(1, v.shape[0]) for v in arrays.values() if isinstance(v, np.ndarray))
        step = max(self.chunk_rows, min(MAX_CHUNK_ROWS, CHUNK_BYTES // max(1, row_bytes)))
        for a in range(0, n, step):
            b = min(n, a + step)
            block = {k: (v[a:b] if isinstance(v, np.ndarray | list) else v) for k, v in arrays.items()}
            index = [_TimeSlice(nm, col.slice(a, b - a)) for nm, col in cached[1]]
            self.rec.send_columns(path, indexes=index, columns=build(**block))
        self.entities[path] = self.entities.get(path, 0) + n

    def index(self, t_ns: np.ndarray) -> list[rr.TimeColumn]:
        """The ``time`` (and ``log_time``) columns of samples at ``t_ns``."""
        cols = [rr.TimeColumn(E.TIMELINE, duration=np.asarray(t_ns, dtype=np.int64).astype("timedelta64[ns]"))]
        if self.start_ns is not None:
            ts = (np.int64(self.start_ns) + np.asarray(t_ns, dtype=np.int64)).astype("datetime64[ns]")
            cols.append(rr.TimeColumn(E.LOG_TIME, timestamp=ts))
        return cols

    def scalars(
        self,
        path: str,
        t_ns: np.ndarray,
        values: np.ndarray,
        series: Sequence[str],
        colors: Sequence[Sequence[int]] | None = None,
    ) -> None:
        """A (n, m) array as m named series of one entity."""
        v = np.asarray(values, dtype=np.float64)
        if v.ndim == 1:
            v = v[:, None]
        self.rec.log(path, rr.SeriesLines(names=list(series), colors=colors), static=True)
        self.send(path, t_ns, lambda v: [_scalar_column(v)], v=v)


# --- public API ----------------------------------------------------------------------------------
def stream_trials(
    trials: Trial | Sequence[Trial],
    *,
    recording: rr.RecordingStream,
    robot: RobotModel | None = None,
    design: Trial | None = None,
    design_offset_s: float | None = None,
    force_scale: float = DEFAULT_FORCE_SCALE,
    torque_scale: float = DEFAULT_TORQUE_SCALE,
    ghost_rgba: tuple[int, int, int, int] = GHOST_RGBA,
    torque_model: bool = True,
    scene_rate_hz: float | None = SCENE_RATE_HZ,
    chunk_rows: int = CHUNK_ROWS,
    progress: bool | None = None,
) -> StreamSummary:
    """Send a measured (or simulated) trial and/or a designed one to ``recording``.

    Args:
        trials: one trial or several; at most one measured/simulated and one designed (by ``role``).
        recording: the Rerun recording to log into (a file sink, a viewer...).
        robot: the robot model; default ``load_robot(trial.robot or "tetsu")``.
        design: the designed motion (same as passing it in ``trials`` with role ``designed``).
        design_offset_s: shift of the designed trial on the measured clock [s]; default: found by
            ``align_offset_ns`` (least squares on the joint velocities; ``q_ref`` if the log has it).
        force_scale: force arrow length per newton [m/N].
        torque_scale: torque arrow length per newton metre [m/(N m)].
        ghost_rgba: colour of the designed robot when it is drawn beside a measured one (alpha < 255).
        torque_model: draw the second copy of the measured robot that carries the torque arrows.
        scene_rate_hz: highest rate of the 3-D scene and of what is computed from the motion (robot
            poses, arrows, ZMP, GCoM, support polygon, tool speed): faster trials are shown at every
            k-th sample (exact samples). The logged signals are plotted at their full rate.
            None: every sample.
        chunk_rows: rows per ``send_columns`` block.
        progress: show a progress bar over the stages on stderr; None: for trials of more than
            ``PROGRESS_ROWS`` samples.

    Returns:
        A summary of the entities written (paths, row counts, alignment offset, notes).

    Raises:
        ViewerError: no trial, two trials of the same kind, or a trial without joint angles.
    """
    measured, designed = _pick(trials, design)
    if not force_scale > 0 or not torque_scale > 0:
        raise ViewerError(f"arrow scales must be > 0, found force_scale={force_scale}, torque_scale={torque_scale}")
    if len(ghost_rgba) != 4 or not all(0 <= int(c) <= 255 for c in ghost_rgba):
        raise ViewerError(f"ghost_rgba must be 4 integers in 0..255 (r, g, b, alpha), found {tuple(ghost_rgba)}")
    primary = measured if measured is not None else designed
    assert primary is not None  # _pick guarantees one
    if robot is None:
        from impactlog.robot import load_robot

        robot = load_robot(primary.robot or "tetsu")
    ctx = _Ctx(recording, robot, primary.start_ns, int(chunk_rows))

    if progress or (
        progress is None
        and max(t[names.Q_REF if names.Q not in t else names.Q].rows for t in (measured, designed) if t is not None)
        > PROGRESS_ROWS
    ):
        from tqdm import tqdm

        ctx.bar = tqdm(total=8 if measured is not None else 2, desc="rrd", unit="stage", leave=False)
    recording.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    offset_ns: int | None = None
    robots: dict[str, RobotEntities] = {}
    if measured is not None:
        if designed is not None:
            offset_ns = (
                int(round(design_offset_s * names.NS_PER_S))
                if design_offset_s is not None
                else align_offset_ns(measured, designed)
            )
            designed = designed.shifted(offset_ns)
            ctx.notes.append(f"designed motion shifted by {offset_ns / names.NS_PER_S:+.4f} s onto the measured clock")
        m, ms = _motion(ctx, measured, "measured", scene_rate_hz=scene_rate_hz)
        floor = _in_thread(_floor, robot, measured, ms)
        # the logged signals' plots first: Rerun encodes and writes their chunks in its own threads while
        # the scene below is computed (sent last, they were still being written after the scene was done)
        _stream_other(ctx, measured, drawn_as_design=names.Q_REF if designed is None else None)
        ctx.step("joints")
        robots[E.MEASURED] = _stream_robot(ctx, E.MEASURED, ms, None)
        ctx.step("robot")
        if torque_model:  # its meshes ride on the measured copy's frames: no second set of transforms
            robots[E.TORQUE_MODEL] = _stream_robot(
                ctx, E.TORQUE_MODEL, ms, TORQUE_MODEL_RGBA, moved_by=robots[E.MEASURED]
            )
        d = None
        ghost = (int(ghost_rgba[0]), int(ghost_rgba[1]), int(ghost_rgba[2]), int(ghost_rgba[3]))
        if designed is not None:
            d, ds = _motion(ctx, designed, "designed", signal=_joint_signal(designed), scene_rate_hz=scene_rate_hz)
            robots[E.DESIGNED] = _stream_robot(ctx, E.DESIGNED, ds, ghost)
            _hide_outside(ctx, robots[E.DESIGNED], ds, ms.t_ns)
            _stream_zmp_designed(ctx, ds)
            _stream_velocity_limits(ctx, d)
        elif names.Q_REF in measured:
            # the commanded ghost draws joints only (no tool speed, no velocity limits): no dq to differentiate
            d, ds = _motion(
                ctx, measured, "commanded", signal=names.Q_REF, scene_rate_hz=scene_rate_hz, velocities=False
            )
            robots[E.DESIGNED] = _stream_robot(ctx, E.DESIGNED, ds, ghost)
            ctx.notes.append("no designed motion given: the ghost shows the commanded joints (q_ref)")
        ctx.step("ghost")
        _stream_joints(ctx, m, d)  # 1 kHz plots too: before the floor's computations, as above
        ctx.step("joint plots")
        _stream_wrenches(ctx, measured, ms, force_scale, torque_scale, scene_rate_hz)
        ctx.step("wrenches")
        _stream_floor(ctx, floor.result())
        ctx.step("floor")
        _stream_tool(ctx, ms)
        ctx.step("tool")
        _stream_events(ctx, measured, ms)
        if not _stream_scene(ctx, measured) and designed is not None:
            _stream_scene(ctx, designed)
        ctx.step("signals")
    else:
        assert designed is not None
        d, ds = _motion(ctx, designed, "designed", signal=_joint_signal(designed), scene_rate_hz=scene_rate_hz)
        floor = _in_thread(_floor, robot, designed, ds)
        robots[E.DESIGNED] = _stream_robot(ctx, E.DESIGNED, ds, None)  # alone: drawn solid
        _stream_floor(ctx, floor.result())
        ctx.step("floor")
        _stream_joints(ctx, None, d)
        _stream_tool(ctx, ds)
        _stream_velocity_limits(ctx, d)
        _stream_events(ctx, designed, ds)
        _stream_scene(ctx, designed)
        _stream_other(ctx, designed)
        ctx.step("signals")
    _log_notes(ctx, measured, designed, force_scale, torque_scale)
    if ctx.bar is not None:
        ctx.bar.close()
    return StreamSummary(
        robots=robots,
        entities=dict(ctx.entities),
        design_offset_ns=offset_ns,
        force_scale=float(force_scale),
        torque_scale=float(torque_scale),
        notes=tuple(ctx.notes),
    )


def _in_thread(fn: Callable[..., _Floor], robot: RobotModel, *args: Any) -> Future[_Floor]:
    """Run ``fn(robot, *args)`` in a worker thread: the floor's numpy work (ZMPs, CoM, hulls) releases the
    GIL, so it runs while this thread hands the plots and transforms to Rerun."""
    for attr in ("tree", "mass", "frame_names", "_parent_link", "_half_base"):  # built once, not raced
        getattr(robot, attr, None)
    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="impactlog-floor")
    try:
        return pool.submit(fn, robot, *args)
    finally:
        pool.shutdown(wait=False)


def align_offset_ns(measured: Trial, designed: Trial) -> int:
    """Shift [ns] that puts the designed motion on the measured clock (designed t = 0 at this time).

    The analysis' alignment, ``impactlog.analysis.trial.design_offset_s``: least squares on the joint
    velocities of the joints both trials have (``q_ref`` on the measured side when the log has it).

    Raises:
        ViewerError: no joint in common, or the designed motion does not move (pass an explicit offset).
    """
    from impactlog.analysis.trial import design_offset_s
    from impactlog.errors import AnalysisError

    try:
        offset_s, _ = design_offset_s(measured, designed)
    except AnalysisError as exc:
        raise ViewerError(
            f"cannot align the designed motion: {exc}; pass an explicit offset (--design-offset SECONDS)"
        ) from None
    return int(round(offset_s * names.NS_PER_S))


def convert_to_rrd(trials: Sequence[Trial], out: str | Path, args: Any = None) -> Path:
    """Write ``trials`` (a measured one and optionally a designed one) to the ``.rrd`` file ``out``.

    The impact blueprint (or ``args.blueprint``) is embedded as the default layout. The file is
    written to a temporary name and renamed, so a failure leaves nothing behind.

    Args:
        trials: the trials of one recording.
        out: the ``.rrd`` path; its stem is the recording id.
        args: optional argparse namespace with ``blueprint``, ``speed``, ``at`` (an event or time
            to open at), ``design`` (a designed motion to add as the ghost), ``design_offset``,
            ``force_scale``, ``torque_scale``, ``scene_rate`` (Hz, 0 = every sample), ``robot``
            (missing attributes take the defaults).
    """
    from impactlog import blueprints
    from impactlog.commands.view import scene_rate

    out = Path(out)
    selection_s = None
    if getattr(args, "at", None) and trials:  # --at EVENT[:N]|SECONDS: open there (a looped time selection)
        from impactlog.commands.view import resolve_at

        selection_s = resolve_at(trials[0], args.at).selection_s
    bp = blueprints.get(
        getattr(args, "blueprint", None) or blueprints.DEFAULT,
        speed=float(getattr(args, "speed", None) or blueprints.DEFAULT_SPEED),
        selection_s=selection_s,
    )
    robot = _robot_arg(getattr(args, "robot", None))
    trials = list(trials)
    if getattr(args, "design", None):
        from impactlog.commands.view import load_design

        trials.append(load_design(args.design, getattr(args, "robot", None)))
    with rrd_file(out, out.stem, bp) as rec:
        stream_trials(
            trials,
            recording=rec,
            robot=robot,
            design_offset_s=getattr(args, "design_offset", None),
            force_scale=float(getattr(args, "force_scale", None) or DEFAULT_FORCE_SCALE),
            torque_scale=float(getattr(args, "torque_scale", None) or DEFAULT_TORQUE_SCALE),
            scene_rate_hz=scene_rate(getattr(args, "scene_rate", None)),
        )
    return out


@contextmanager
def rrd_file(out: str | Path, recording_id: str, blueprint: Any) -> Iterator[rr.RecordingStream]:
    """A recording written to the ``.rrd`` file ``out`` with ``blueprint`` as its default layout.

    The file is written under a temporary name and renamed when the block ends without error, so a
    failure leaves nothing behind (and an older file of that name untouched).
    """
    from impactlog import blueprints

    out = Path(out)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.part")
    rec = rr.RecordingStream(blueprints.APPLICATION_ID, recording_id=recording_id)
    try:
        rec.save(str(tmp), default_blueprint=blueprint)
        yield rec
        rec.flush()
        rec.disconnect()
        os.replace(tmp, out)
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise


def _convert_one(path: str, out: str, args: Any) -> str:
    """One input -> one ``.rrd`` (a worker of ``convert_each_to_rrd``)."""
    from impactlog.commands.common import open_input

    trial = open_input(path, robot=getattr(args, "robot", None), lenient=bool(getattr(args, "lenient", False)))
    return str(convert_to_rrd([trial], out, args))


def convert_each_to_rrd(inputs: Sequence[str], out: str | Path, args: Any = None, *, jobs: int = 1) -> list[Path]:
    """Convert every input (a log or a trial directory) to its own recording.

    Args:
        inputs: the inputs, one recording each (recording id = the input's file stem).
        out: a directory (created): one ``<stem>.rrd`` per input; or a ``.rrd`` path: every
            recording merged into that one file (``rerun rrd merge``; the viewer lists them).
        args: the options of ``convert_to_rrd``.
        jobs: worker processes (inputs are independent).

    Raises:
        ViewerError: two inputs with the same stem, or the merge fails (its message is included).
    """
    import subprocess
    import tempfile
    from concurrent.futures import ProcessPoolExecutor

    from tqdm import tqdm

    out = Path(out)
    merged = out.suffix == ".rrd"
    stems = [Path(str(p).rstrip("/")).name.split(".")[0] or "recording" for p in inputs]
    dupes = sorted({s for s in stems if stems.count(s) > 1})
    if dupes:
        raise ViewerError(f"inputs with the same name would write the same recording: {', '.join(dupes)}")
    with tempfile.TemporaryDirectory(prefix="impactlog-rrd-", dir=out.parent if merged else None) as tmp:
        target = Path(tmp) if merged else out
        target.mkdir(parents=True, exist_ok=True)
        outs = [str(target / f"{s}.rrd") for s in stems]
        bar = tqdm(total=len(inputs), unit="file", disable=len(inputs) < 2, desc="rrd")
        if jobs > 1 and len(inputs) > 1:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                futures = [pool.submit(_convert_one, str(p), o, args) for p, o in zip(inputs, outs, strict=True)]
                for f in futures:
                    f.result()
                    bar.update()
        else:
            for p, o in zip(inputs, outs, strict=True):
                _convert_one(str(p), o, args)
                bar.update()
        bar.close()
        if not merged:
            return [Path(o) for o in outs]
        import rerun_cli

        exe = Path(rerun_cli.__file__).parent / "rerun"
        part = out.with_name(f".{out.name}.{os.getpid()}.part")
        res = subprocess.run([str(exe), "rrd", "merge", *outs, "-o", str(part)], capture_output=True, text=True)
        if res.returncode != 0:
            part.unlink(missing_ok=True)
            raise ViewerError(f"rerun rrd merge failed for {out}: {res.stderr.strip().splitlines()[-1:]}")
        os.replace(part, out)
        return [out]


# --- selection and alignment ---------------------------------------------------------------------
def _pick(trials: Trial | Sequence[Trial], design: Trial | None) -> tuple[Trial | None, Trial | None]:
    items = [trials] if isinstance(trials, Trial) else list(trials)
    if design is not None:
        items.append(design)
    measured = [t for t in items if t.role != names.ROLE_DESIGNED]
    designed = [t for t in items if t.role == names.ROLE_DESIGNED]
    if not items:
        raise ViewerError("nothing to stream: expected at least one trial (measured, simulated or designed)")
    if len(measured) > 1 or len(designed) > 1:
        raise ViewerError(
            f"one recording shows one measured and one designed motion; found "
            f"{len(measured)} measured/simulated and {len(designed)} designed trials "
            f"(sources: {', '.join(s for t in items for s in t.sources) or 'in memory'}); "
            f"stream the others into their own recordings"
        )
    for t in items:
        if names.Q not in t and not (t.role == names.ROLE_DESIGNED and names.Q_REF in t):
            raise ViewerError(
                f"a {t.role} trial needs joint angles '{names.Q}' to draw the robot; it has: "
                f"{', '.join(t.signals) or '(none)'} ({', '.join(t.sources) or 'in memory'})"
            )
    return (measured[0] if measured else None), (designed[0] if designed else None)


def _robot_arg(robot: Any) -> RobotModel | None:
    if robot is None or not isinstance(robot, str | Path):
        return robot
    from impactlog.robot import load_robot

    return load_robot(str(robot))


# --- the motion of one robot copy ----------------------------------------------------------------
@dataclass(frozen=True)
class _Motion:
    label: str
    t_ns: np.ndarray
    q: np.ndarray  # (n, nj) in robot.joint_names order
    base: np.ndarray  # (n, 7)
    dq: np.ndarray | None
    present: tuple[bool, ...]  # per robot joint: was it in the trial?

    def every(self, k: int) -> _Motion:
        """Every ``k``-th sample (exact samples, no resampling)."""
        if k <= 1:
            return self
        return replace(
            self, t_ns=self.t_ns[::k], q=self.q[::k], base=self.base[::k], dq=None if self.dq is None else self.dq[::k]
        )


def scene_step(t_ns: np.ndarray, max_rate_hz: float | None) -> int:
    """Sample step that keeps a signal sampled at ``t_ns`` at or under ``max_rate_hz`` (1: every sample)."""
    if max_rate_hz is None or t_ns.shape[0] < 3:
        return 1
    rate = names.NS_PER_S / float(np.median(np.diff(t_ns)))
    return max(1, int(np.ceil(rate / max_rate_hz - 1e-9)))


def _joint_signal(trial: Trial) -> str:
    """``q``, or for a designed motion that only has the command, ``q_ref``."""
    return names.Q if names.Q in trial else names.Q_REF


def _joints_on(sig: Signal, joint_names: Sequence[str], t_ns: np.ndarray, same_clock: bool) -> np.ndarray:
    """(n, nj) values of ``sig`` in the robot's joint order on the clock ``t_ns`` (0 where absent)."""
    out = np.zeros((t_ns.shape[0], len(joint_names)))
    cols = [j for j in joint_names if j in sig.columns]
    part = sig.select(cols)
    vals = part.values if same_clock else part.resample(t_ns, method="linear").values
    out[:, [list(joint_names).index(j) for j in cols]] = np.nan_to_num(vals)
    return out


def _motion(
    ctx: _Ctx,
    trial: Trial,
    label: str,
    *,
    signal: str = names.Q,
    scene_rate_hz: float | None = None,
    velocities: bool = True,
) -> tuple[_Motion, _Motion]:
    """The joint motion of ``trial`` at full rate (no base) and its 3-D scene samples (with the base).

    Joints are put in the robot's order (missing ones held at 0, noted); the base pose is the trial's
    ``base`` (interpolated onto the scene samples) or, without one, the feet-flat assumption. The
    velocities are the trial's ``dq`` or the derivative of the joints (not computed with
    ``velocities=False``: a copy that only draws joints).
    """
    from impactlog import kinematics

    robot = ctx.robot
    sig = trial[signal]
    joint_names = list(robot.joint_names)
    unknown = [c for c in sig.columns if c not in joint_names]
    if unknown:
        raise ViewerError(
            f"{label} '{signal}' has joints the robot '{robot.name}' does not have: "
            f"{', '.join(unknown[:8])}{'...' if len(unknown) > 8 else ''}; the model has: "
            f"{', '.join(joint_names[:6])}... ({len(joint_names)} joints); a log of another robot "
            f"needs its model: --robot MODEL (URDF or OpenHRP .wrl)"
        )
    present = [j in sig.columns for j in joint_names]
    if tuple(sig.columns) == tuple(joint_names):
        q = sig.values  # already in the robot's order: no copy
    else:
        q = np.zeros((sig.rows, len(joint_names)))
        cols = [sig.columns.index(j) for j in joint_names if j in sig.columns]
        q[:, np.flatnonzero(present)] = sig.values[:, cols]
    missing = [j for j, p in zip(joint_names, present, strict=True) if not p]
    if missing:
        ctx.notes.append(
            f"{label}: {len(missing)} joints not in '{signal}' held at 0 rad: {', '.join(missing[:6])}"
            f"{'...' if len(missing) > 6 else ''}"
        )
    dq = None
    if signal == names.Q and names.DQ in trial:
        dsig = trial[names.DQ]
        same_clock = dsig.rows == sig.rows and np.array_equal(dsig.t_ns, sig.t_ns)
        if same_clock and tuple(dsig.columns) == tuple(joint_names) and np.isfinite(dsig.values).all():
            dq = dsig.values
        else:
            dq = _joints_on(dsig, joint_names, sig.t_ns, same_clock)
    elif velocities and sig.rows > 2:
        dq = kinematics.differentiate(sig.t_s, q)
    full = _Motion(label, sig.t_ns, q, np.zeros((0, 7)), dq, tuple(present))
    k = scene_step(sig.t_ns, scene_rate_hz)
    scene = replace(full.every(k), base=np.zeros((0, 7)))
    if k > 1:
        ctx.notes.append(
            f"{label}: 3-D scene and derived quantities at one sample in {k} (at most {scene_rate_hz:g} Hz); "
            f"logged signals plotted at full rate"
        )
    if names.BASE in trial:
        b = trial[names.BASE].select(names.POSE_COLUMNS)
        base = b.resample(scene.t_ns, method="linear").values
        bad = np.isnan(base).any(axis=1)
        if bad.any():  # outside the base signal's span: hold its ends
            base[bad] = b.resample(scene.t_ns[bad], method="previous").values
            still = np.isnan(base).any(axis=1)
            base[still] = b.values[0]
        base[:, 3:] /= np.linalg.norm(base[:, 3:], axis=1, keepdims=True)
    else:
        base = kinematics.base_from_feet(robot, scene.q, foot="rsole")
        ctx.notes.append(f"{label}: no '{names.BASE}' signal; base placed with the right sole flat on the floor")
    return full, replace(scene, base=np.asarray(base, dtype=np.float64))


# --- robot copies ---------------------------------------------------------------------------------
def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of xyzw quaternions, broadcast over leading axes."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def _quat_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(n, 4) xyzw quaternions of rotations by ``angle`` [rad] about the unit ``axis``."""
    h = 0.5 * np.asarray(angle, dtype=np.float64)
    s = np.sin(h)[:, None]
    return np.concatenate([s * axis[None, :], np.cos(h)[:, None]], axis=1)


def _quat_rpy(rpy: Sequence[float]) -> np.ndarray:
    """xyzw quaternion of URDF roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r))."""
    r, p, y = rpy
    qx = _quat_axis_angle(np.array([1.0, 0, 0]), np.array([r]))
    qy = _quat_axis_angle(np.array([0, 1.0, 0]), np.array([p]))
    qz = _quat_axis_angle(np.array([0, 0, 1.0]), np.array([y]))
    return _quat_mul(qz, _quat_mul(qy, qx))[0]


def _urdf_tree(robot: RobotModel, copy: str) -> UrdfTree:
    from rerun.urdf import UrdfTree

    mesh_dir = getattr(robot, "mesh_dir", None)
    if mesh_dir:  # package:// URIs resolve through ROS_PACKAGE_PATH in this process
        pkg_root = str(Path(mesh_dir).resolve().parent.parent)
        cur = os.environ.get("ROS_PACKAGE_PATH", "")
        if pkg_root not in cur.split(os.pathsep):
            os.environ["ROS_PACKAGE_PATH"] = os.pathsep.join([p for p in (cur, pkg_root) if p])
    return UrdfTree.from_file_path(
        str(robot.urdf_path),
        entity_path_prefix=copy,
        frame_prefix=f"{copy}/",
        static_transform_entity_path=f"{copy}/tf_static",
    )


def _stream_robot(
    ctx: _Ctx, copy: str, m: _Motion, rgba: tuple[int, int, int, int] | None, *, moved_by: RobotEntities | None = None
) -> RobotEntities:
    """One robot copy: its meshes (static) and its kinematic tree (a transform row per sample), or,
    with ``moved_by``, meshes that ride on another copy's kinematic frames (no transforms of its own)."""
    rec, robot = ctx.rec, ctx.robot
    tree = _urdf_tree(robot, copy)
    root = tree.root_link().name
    kin = E.kinematic_root(copy)
    links = {root: f"{kin}/{root}"} if moved_by is None else dict(moved_by.links)
    pending = list(tree.joints()) if moved_by is None else []
    while pending:  # parents before children, whatever the URDF's order
        rest = [j for j in pending if j.parent_link not in links]
        for j in pending:
            if j.parent_link in links:
                links[j.child_link] = f"{links[j.parent_link]}/{j.name}"
        if len(rest) == len(pending):
            raise ViewerError(
                f"URDF {robot.urdf_path}: joints {', '.join(j.name for j in rest)} hang from links "
                f"not connected to the root '{root}'"
            )
        pending = rest

    # meshes once (static), without the importer's joint transforms and without collision shapes
    chunks = [c for c in tree.stream(include_joint_transforms=False) if "/collision_geometries" not in c.entity_path]
    rr.send_chunks(chunks, recording=rec)
    geometry_kinds: dict[str, str] = {}
    for c in chunks:
        for n in c.to_record_batch().schema.names:
            arch = n.split(":", 1)[0]
            if arch in ("Asset3D", "Boxes3D", "Ellipsoids3D", "Cylinders3D", "Capsules3D", "Mesh3D"):
                geometry_kinds[c.entity_path] = arch
    rec.log(f"/{copy}/{tree.name}", rr.CoordinateFrame("tf#" + links[root]), static=True)
    visuals: dict[str, tuple[str, ...]] = {}
    for link, path in links.items():
        vis = tuple(tree.get_visual_geometry_paths(link))
        visuals[link] = vis
        for g in vis:
            rec.log(g, rr.CoordinateFrame("tf#" + path), static=True)
            if rgba is not None:
                rec.log(g, _recolor(geometry_kinds.get(g, "Asset3D"), rgba), static=True)

    if moved_by is not None:
        return RobotEntities(
            copy=copy, links=links, visuals=visuals, joints=dict(moved_by.joints), rows=moved_by.rows, rgba=rgba
        )

    # the floating base
    t = m.t_ns
    ctx.send(
        links[root],
        t,
        _transform_columns,
        tr=np.ascontiguousarray(m.base[:, :3]),
        qu=np.ascontiguousarray(m.base[:, 3:]),
    )

    # one entity per joint: static origin, temporal motion
    index = {n: i for i, n in enumerate(robot.joint_names)}
    joints: dict[str, str] = {}
    for j in tree.joints():
        path = links[j.child_link]
        xyz = np.asarray(j.origin_xyz, dtype=np.float64)
        q0 = _quat_rpy(j.origin_rpy)
        value = _joint_value(j, index, m)
        if j.joint_type in ("revolute", "continuous") and value is not None:
            axis = np.asarray(j.axis, dtype=np.float64)
            axis = axis / np.linalg.norm(axis)
            # every temporal row carries the whole transform: the viewer does not combine a temporal
            # rotation with a static translation of the same entity (checked in the 0.41 transform graph)
            # q0 (x) (sin(h) axis, cos(h)) = cos(h) q0 + sin(h) (q0 (x) (axis, 0)): two columns of products
            # (in float32, what Rerun stores: no float64 rows to build and convert)
            h = 0.5 * np.asarray(value, dtype=np.float64)
            u = _quat_mul(q0, np.append(axis, 0.0)).astype(np.float32)
            cos_h, sin_h = np.cos(h).astype(np.float32)[:, None], np.sin(h).astype(np.float32)[:, None]
            tr, quat = np.tile(xyz.astype(np.float32), (t.shape[0], 1)), cos_h * q0.astype(np.float32) + sin_h * u
            ctx.send(path, t, _transform_columns, tr=tr, qu=quat)
            joints[j.name] = path
        elif j.joint_type == "prismatic" and value is not None:
            axis = np.asarray(j.axis, dtype=np.float64)
            axis = axis / np.linalg.norm(axis)
            rot = _quat_rotate(q0, axis)
            ctx.send(
                path,
                t,
                _transform_columns,
                tr=xyz[None, :] + value[:, None] * rot,
                qu=np.tile(q0, (t.shape[0], 1)),
            )
            joints[j.name] = path
        else:  # fixed (or a movable joint the trial does not drive): its origin only
            rec.log(path, rr.Transform3D.from_fields(translation=xyz, quaternion=rr.Quaternion(xyzw=q0)), static=True)
    return RobotEntities(copy=copy, links=links, visuals=visuals, joints=joints, rows=int(t.shape[0]), rgba=rgba)


HIDDEN_SCALE = 1e-5
"""Scale of a hidden robot copy (a 1.6 m robot becomes 16 um: nothing is drawn); not 0: the 0.41 viewer
rejects a singular transform ("invalid transform for component Transform3D:scale")."""


def _hide_outside(ctx: _Ctx, copy: RobotEntities, m: _Motion, clock_ns: np.ndarray) -> None:
    """Hide robot ``copy`` (moving as ``m``) where the recording's ``clock_ns`` runs outside ``m``'s span.

    Its kinematic root (``/<copy>/kin``, the parent of the base link's frame, which has no transform
    of its own) is scaled to ``HIDDEN_SCALE`` before its first and after its last sample, and back to
    1 at its first sample: a designed motion shorter than the measured trial would otherwise hold its
    last pose to the end (or stand at the origin in the zero pose before it starts).
    """
    if m.t_ns.shape[0] == 0 or clock_ns.shape[0] == 0:
        return
    t0, t1 = int(m.t_ns[0]), int(m.t_ns[-1])
    rows: list[tuple[int, float]] = []
    if int(clock_ns[0]) < t0:
        rows.append((int(clock_ns[0]), HIDDEN_SCALE))
    rows.append((t0, 1.0))
    if int(clock_ns[-1]) > t1:
        rows.append((t1 + 1, HIDDEN_SCALE))
    if len(rows) == 1:
        return
    t = np.array([r[0] for r in rows], dtype=np.int64)
    scale = np.repeat(np.array([r[1] for r in rows])[:, None], 3, axis=1)
    path = E.kinematic_root(copy.copy)
    ctx.rec.send_columns(path, indexes=ctx.index(t), columns=[_vec_column(rr.Transform3D.descriptor_scale(), scale)])
    ctx.entities[path] = len(rows)
    ctx.notes.append(
        f"{copy.copy} robot shown only during its motion ({t0 / names.NS_PER_S:.3f} .. {t1 / names.NS_PER_S:.3f} s)"
    )


def _joint_value(j: Any, index: Mapping[str, int], m: _Motion) -> np.ndarray | None:
    if j.joint_type not in ("revolute", "continuous", "prismatic"):
        return None
    mimic = j.mimic
    if mimic is not None and mimic.joint in index:
        return m.q[:, index[mimic.joint]] * mimic.multiplier + mimic.offset
    if j.name in index:
        return m.q[:, index[j.name]]
    return None


def _quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def _recolor(kind: str, rgba: tuple[int, int, int, int]) -> Any:
    if kind == "Asset3D":
        return rr.Asset3D.from_fields(albedo_factor=list(rgba))
    if kind == "Mesh3D":
        return rr.Mesh3D.from_fields(albedo_factor=list(rgba))
    cls = getattr(rr, kind)
    return cls.from_fields(colors=[list(rgba)])


# --- wrenches -------------------------------------------------------------------------------------
def _sensor_rgb(sensor: str, axis: int | None = None) -> tuple[int, int, int]:
    hue = SENSOR_HUES.get(sensor, (hash(sensor) % 100) / 100.0)
    light = 0.55 if axis is None else AXIS_LIGHTNESS[axis]
    r, g, b = colorsys.hls_to_rgb(hue, light, 0.85)
    return int(r * 255), int(g * 255), int(b * 255)


def _on_clock(m: _Motion, t_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles and base pose of motion ``m`` at the times ``t_ns`` (zero-order hold)."""
    if t_ns.shape == m.t_ns.shape and np.array_equal(t_ns, m.t_ns):
        return m.q, m.base
    idx = np.clip(np.searchsorted(m.t_ns, t_ns, side="right") - 1, 0, m.t_ns.shape[0] - 1)
    return m.q[idx], m.base[idx]


def _stream_wrenches(
    ctx: _Ctx, trial: Trial, m: _Motion, force_scale: float, torque_scale: float, scene_rate_hz: float | None
) -> None:
    from impactlog import kinematics

    robot, rec = ctx.robot, ctx.rec
    sensors = [s for s in robot.sensors.values() if s.kind == "force"]
    shown = []
    # the sensor frames on the scene clock, in one pass over the tree (F/T ports share q's clock)
    on_scene = {
        s.frame
        for s in sensors
        if (g := trial.get(names.wrench(s.name))) is not None and _same_scene_clock(g.t_ns, m.t_ns, scene_rate_hz)
    }
    poses = kinematics.link_poses(robot, m.q, m.base, links=sorted(on_scene)) if on_scene else {}
    for s in sensors:
        sig = trial.get(names.wrench(s.name))
        if sig is None:
            continue
        w_full = _wrench_values(sig)
        k = scene_step(sig.t_ns, scene_rate_hz)
        t_scene, w = sig.t_ns[::k], w_full[::k]
        if s.frame in poses:
            pose = poses[s.frame]
        else:
            q, base = _on_clock(m, t_scene)
            pose = kinematics.frame_pose(robot, s.frame, q, base)  # (n, 4, 4) world
        rot, pos = pose[:, :3, :3], np.ascontiguousarray(pose[:, :3, 3])
        f_world = np.einsum("nij,nj->ni", rot, w[:, :3])
        t_world = np.einsum("nij,nj->ni", rot, w[:, 3:])
        color = _sensor_rgb(s.name)
        rec.log(
            E.force_arrow(s.name),
            rr.Arrows3D.from_fields(colors=[color], radii=0.006, labels=[s.name], show_labels=False),
            static=True,
        )
        # hands: tail at the sensor; feet: head at the sensor (the floor pushing up), else the arrow
        # would run inside the leg
        vec_f = f_world * force_scale
        orig_f = pos - vec_f if s.name in _foot_sensor_names(robot) else pos
        ctx.send(
            E.force_arrow(s.name),
            t_scene,
            lambda v, o: [
                _vec_column(rr.Arrows3D.descriptor_vectors(), v),
                _vec_column(rr.Arrows3D.descriptor_origins(), o),
            ],
            v=vec_f,
            o=orig_f,
        )
        # three orthogonal arrows: the world-frame torque components, right-hand rule
        n = t_scene.shape[0]
        vec = np.zeros((n, 3, 3))
        vec[:, 0, 0], vec[:, 1, 1], vec[:, 2, 2] = t_world[:, 0], t_world[:, 1], t_world[:, 2]
        orig = np.repeat(pos[:, None, :], 3, axis=1)
        rec.log(
            E.torque_arrows(s.name),
            rr.Arrows3D.from_fields(
                colors=[_sensor_rgb(s.name, a) for a in range(3)],
                radii=0.005,
                labels=[f"{s.name} t{c}" for c in "xyz"],
                show_labels=False,
            ),
            static=True,
        )
        ctx.send(
            E.torque_arrows(s.name),
            t_scene,
            lambda v, o: [
                _vec_column(rr.Arrows3D.descriptor_vectors(), v.reshape(-1, 3), 3),
                _vec_column(rr.Arrows3D.descriptor_origins(), o.reshape(-1, 3), 3),
            ],
            v=vec * torque_scale,
            o=orig,
        )
        # plots: the raw sensor-frame components, in the sensor's colours
        ctx.scalars(
            f"{E.wrench_component_plot(s.name, 'force')}",
            sig.t_ns,
            w_full[:, :3],
            [f"{s.name} {c}" for c in ("fx", "fy", "fz")],
            [_sensor_rgb(s.name, a) for a in range(3)],
        )
        ctx.scalars(
            f"{E.wrench_component_plot(s.name, 'torque')}",
            sig.t_ns,
            w_full[:, 3:],
            [f"{s.name} {c}" for c in ("tx", "ty", "tz")],
            [_sensor_rgb(s.name, a) for a in range(3)],
        )
        shown.append(s.name)
    # the scale, drawn in both 3-D views: a reference arrow beside the feet
    if shown:
        ref_n, ref_nm = 100.0, 10.0
        rec.log(
            f"{E.FORCES}/scale",
            rr.Arrows3D(
                vectors=[[0, 0, ref_n * force_scale]],
                origins=[[0.0, -0.45, 0.0]],
                colors=[(200, 200, 200)],
                radii=0.004,
                labels=[f"{ref_n:g} N = {ref_n * force_scale:.3g} m"],
            ),
            static=True,
        )
        rec.log(
            f"{E.TORQUES}/scale",
            rr.Arrows3D(
                vectors=[[0, 0, ref_nm * torque_scale]],
                origins=[[0.0, -0.45, 0.0]],
                colors=[(200, 200, 200)],
                radii=0.004,
                labels=[f"{ref_nm:g} N m = {ref_nm * torque_scale:.3g} m"],
            ),
            static=True,
        )
        rec.log(
            E.WRENCH_SCALE_NOTE,
            rr.TextDocument(
                f"force arrows: {force_scale:g} m/N ({1 / force_scale:g} N per metre), tail at the sensor\n"
                f"torque arrows: {torque_scale:g} m/(N m), one per world axis, right-hand rule\n"
                f"sensors: {', '.join(shown)}"
            ),
            static=True,
        )
    missing = [s.name for s in sensors if s.name not in shown]
    if missing:
        ctx.notes.append(f"no wrench signal for sensor(s) {', '.join(missing)}: no arrows there")


def _same_scene_clock(t_ns: np.ndarray, scene_t_ns: np.ndarray, scene_rate_hz: float | None) -> bool:
    """True when a signal sampled at ``t_ns`` lands exactly on the scene samples ``scene_t_ns``."""
    sub = t_ns[:: scene_step(t_ns, scene_rate_hz)]
    return sub.shape == scene_t_ns.shape and np.array_equal(sub, scene_t_ns)


def _foot_sensor_names(robot: RobotModel) -> set[str]:
    return {sole.sensor for sole in robot.soles.values() if sole.sensor}


# --- stability ------------------------------------------------------------------------------------
def _wrench_values(sig: Signal) -> np.ndarray:
    """(n, 6) ``fx fy fz tx ty tz`` of a wrench signal (its own array, no copy, when already in that order)."""
    return sig.values if tuple(sig.columns) == names.WRENCH_COLUMNS else sig.select(names.WRENCH_COLUMNS).values


def _foot_wrenches(trial: Trial, robot: RobotModel, t_ns: np.ndarray) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for sole in robot.soles.values():
        sig = trial.get(names.wrench(sole.sensor)) if sole.sensor else None
        if sig is not None and sole.sensor:
            if np.array_equal(sig.t_ns, t_ns):
                out[sole.sensor] = _wrench_values(sig)
            else:
                out[sole.sensor] = sig.select(names.WRENCH_COLUMNS).resample(t_ns, method="previous").values
    return out


def _points(
    ctx: _Ctx, path: str, t_ns: np.ndarray, xyz: np.ndarray, color: Sequence[int], radius: float, label: str
) -> None:
    ok = np.isfinite(xyz).all(axis=1)
    ctx.rec.log(
        path, rr.Points3D.from_fields(colors=[color], radii=radius, labels=[label], show_labels=False), static=True
    )
    ctx.send(
        path, t_ns[ok], lambda p: [_vec_column(rr.Points3D.descriptor_positions(), p)], p=np.ascontiguousarray(xyz[ok])
    )


def _padded_polygons(polygon: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(n, K, 2) NaN-padded vertices and (n,) counts of ``dynamics.support_polygon``'s result (or of one
    (k, 2) hull for every sample)."""
    if hasattr(polygon, "vertices") and hasattr(polygon, "counts"):
        verts, counts = np.asarray(polygon.vertices, dtype=np.float64), np.asarray(polygon.counts, dtype=np.int64)
    else:
        one = np.asarray(polygon, dtype=np.float64)[:, :2]
        verts, counts = np.broadcast_to(one, (n, *one.shape)), np.full(n, one.shape[0])
    if verts.shape[0] != n:
        raise ViewerError(f"support_polygon returned {verts.shape[0]} hulls for {n} samples")
    return verts, counts


def _send_polygons(
    ctx: _Ctx, path: str, t_ns: np.ndarray, verts: np.ndarray, counts: np.ndarray, z: float = 0.002
) -> None:
    """Closed polygons on the floor, one per row, sent only where they change (latest-at holds them).

    Every polygon is closed and padded to the longest one by repeating its first vertex (which draws
    nothing more), so that the strips go to Rerun as one (rows, points, 3) array; a sample without a
    polygon is an all-NaN strip (nothing drawn).
    """
    n, kmax = verts.shape[0], max(int(verts.shape[1]), 1)
    if n == 0:
        return
    width = int(counts.max(initial=0)) + 1
    j = np.arange(width)[None, :]
    src = np.where(j < counts[:, None], j, 0).clip(0, kmax - 1)
    pts = np.full((n, width, 3), z)
    pts[..., :2] = np.take_along_axis(verts, src[..., None], axis=1) if verts.shape[1] else np.nan
    pts[counts == 0] = np.nan
    keep = np.ones(n, dtype=bool)
    if n > 1:
        v = np.nan_to_num(pts, nan=1e9)
        keep[1:] = np.abs(np.diff(v, axis=0)).max(axis=(1, 2)) > 1e-6
    rows = np.flatnonzero(keep)
    for a in range(0, rows.shape[0], ctx.chunk_rows):
        r = rows[a : a + ctx.chunk_rows]
        ctx.rec.send_columns(path, indexes=ctx.index(t_ns[r]), columns=rr.LineStrips3D.columns(strips=pts[r]))
    ctx.entities[path] = ctx.entities.get(path, 0) + int(rows.shape[0])


def _polygon_bounds(verts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) minimum and maximum x, y of each polygon (NaN where there is none)."""
    lo, hi = np.full((verts.shape[0], 2), np.nan), np.full((verts.shape[0], 2), np.nan)
    ok = counts > 0
    if ok.any():
        with np.errstate(invalid="ignore"):
            lo[ok] = np.nanmin(verts[ok], axis=1)
            hi[ok] = np.nanmax(verts[ok], axis=1)
    return lo, hi


@dataclass(frozen=True)
class _Floor:
    """What the floor views show, computed from the motion (``_floor``) before anything is sent."""

    t_ns: np.ndarray
    gcom: np.ndarray  # (n, 3)
    zmps: dict[str, np.ndarray]  # kind -> (n, 3)
    margins: dict[str, np.ndarray]  # kind -> (n,)
    footprints: tuple[np.ndarray, np.ndarray, np.ndarray, list[np.ndarray]] | None  # rows, centres, quats, halves
    verts: np.ndarray  # (n, K, 2) support polygon
    counts: np.ndarray  # (n,)
    notes: tuple[str, ...]


def _floor(robot: RobotModel, trial: Trial, m: _Motion) -> _Floor:
    """GCoM, the ZMPs, footprints and support polygon of ``m`` (pure numpy: runs in a worker thread
    while the plots are sent)."""
    from impactlog import dynamics, kinematics, spatial

    t = m.t_ns
    notes: list[str] = []
    wrenches = _foot_wrenches(trial, robot, t)
    # the sole and foot-sensor frames in one pass over the legs, shared by the F/T ZMP, the footprints
    # and the support polygon
    soles = list(robot.soles.values())
    frames = [s.frame for s in soles]
    frames += [robot.sensors[s.sensor].frame for s in soles if s.sensor in wrenches and s.sensor in robot.sensors]
    poses = kinematics.link_poses(robot, m.q, m.base, links=frames) if frames else {}
    gcom = np.asarray(dynamics.gcom(robot, m.q, m.base))
    zmps: dict[str, np.ndarray] = {}
    foot_sensors = [s.sensor for s in robot.soles.values() if s.sensor]
    if wrenches and len(wrenches) == len(foot_sensors):
        zmps["ft"] = np.asarray(dynamics.zmp_from_wrenches(robot, m.q, m.base, wrenches, poses=poses))
    elif wrenches and len(wrenches) != len(foot_sensors):
        notes.append(f"ZMP from F/T needs every foot sensor ({', '.join(foot_sensors)}); found {', '.join(wrenches)}")
    if t.shape[0] > 4:
        zmps["multibody"] = np.asarray(
            dynamics.zmp_multibody(robot, m.t_ns / names.NS_PER_S, m.q, m.base, cutoff_hz=_cutoff(m))
        )
    logged = trial.get(names.ZMP)
    if logged is not None and logged.frame in ("", "world") and all(c in logged.columns for c in names.XYZ):
        zmps["logged"] = logged.select(names.XYZ).resample(t, method="previous").values
    elif logged is not None:
        notes.append(
            f"logged zmp is in frame '{logged.frame}' with columns {', '.join(logged.columns)}, "
            f"not world x y z: plotted under {E.signal_plot(logged.name)}, not drawn on the floor"
        )

    # footprints: the sole rectangles (flat wireframe boxes) where the feet are, kept where they move
    footprints = None
    if soles:
        centers, quats = [], []
        half = []
        for sole in soles:
            corners = np.asarray(sole.corners, dtype=np.float64)
            pose = poses[sole.frame]
            centers.append(pose[:, :3, 3] + pose[:, :3, :3] @ corners.mean(axis=0))
            quats.append(spatial.matrix_to_quat(pose[:, :3, :3]))
            half.append(np.append(0.5 * (corners.max(axis=0) - corners.min(axis=0))[:2], 0.0005))
        c, qu = np.stack(centers, axis=1), np.stack(quats, axis=1)  # (n, S, 3), (n, S, 4)
        c[..., 2] = np.maximum(c[..., 2], 0.0) + 0.001
        keep = np.ones(c.shape[0], dtype=bool)
        keep[1:] = (np.abs(np.diff(c, axis=0)).max(axis=(1, 2)) > 1e-6) | (
            np.abs(np.diff(qu, axis=0)).max(axis=(1, 2)) > 1e-6
        )
        rows = np.flatnonzero(keep)
        footprints = (rows, c[rows], qu[rows], half)

    # support polygon and the ZMP against it
    polygon = dynamics.support_polygon(robot, m.q, m.base, wrenches or None, poses=poses)
    verts, counts = _padded_polygons(polygon, t.shape[0])
    margins = {key: np.asarray(dynamics.zmp_margin(z[:, :2], polygon)) for key, z in zmps.items()}
    return _Floor(t, gcom, zmps, margins, footprints, verts, counts, tuple(notes))


ZMP_LOOK = {
    "ft": (E.ZMP_FT, 0.014, "ZMP (F/T)"),
    "multibody": (E.ZMP_MULTIBODY, 0.012, "ZMP (multibody)"),
    "logged": (E.ZMP_LOGGED, 0.010, "ZMP (log)"),
}
"""Entity, point radius [m] and label of each kind of ZMP on the floor."""


def _stream_floor(ctx: _Ctx, f: _Floor) -> None:
    """Send what ``_floor`` computed: GCoM, ZMPs, footprints, polygon, the ZMP plots and margins."""
    rec, t = ctx.rec, f.t_ns
    ctx.notes.extend(f.notes)
    _points(ctx, E.GCOM, t, f.gcom, GCOM_COLOR, 0.012, "GCoM")
    for key, z in f.zmps.items():
        path, radius, label = ZMP_LOOK[key]
        _points(ctx, path, t, z, ZMP_COLORS[key], radius, label)
    if f.footprints is not None:
        rows, c, qu, half = f.footprints
        ns = c.shape[1]
        rec.log(
            E.FOOTPRINTS,
            rr.Boxes3D.from_fields(half_sizes=half, colors=[FOOTPRINT_COLOR], radii=0.002, fill_mode="majorwireframe"),
            static=True,
        )
        ctx.send(
            E.FOOTPRINTS,
            t[rows],
            lambda c, q: rr.Boxes3D.columns(centers=c.reshape(-1, 3), quaternions=q.reshape(-1, 4)).partition(
                np.full(c.shape[0], ns)
            ),
            c=c,
            q=qu,
        )
    rec.log(E.SUPPORT_POLYGON, rr.LineStrips3D.from_fields(colors=[POLYGON_COLOR], radii=0.003), static=True)
    _send_polygons(ctx, E.SUPPORT_POLYGON, t, f.verts, f.counts)
    lo, hi = _polygon_bounds(f.verts, f.counts)
    for a, axis in enumerate("xy"):
        base = E.zmp_plot(axis)
        ctx.scalars(f"{base}/polygon_min", t, lo[:, a], [f"polygon min {axis}"], [POLYGON_COLOR])
        ctx.scalars(f"{base}/polygon_max", t, hi[:, a], [f"polygon max {axis}"], [POLYGON_COLOR])
        ctx.scalars(f"{base}/gcom", t, f.gcom[:, a], [f"GCoM {axis}"], [GCOM_COLOR])
        for key, z in f.zmps.items():
            ctx.scalars(f"{base}/{key}", t, z[:, a], [f"ZMP {key} {axis}"], [ZMP_COLORS[key]])
    for key, margin in f.margins.items():
        ctx.scalars(f"{E.ZMP_MARGIN}/{key}", t, margin, [f"margin ZMP {key}"], [ZMP_COLORS[key]])


def _cutoff(m: _Motion) -> float | None:
    """The low-pass cutoff for a measured motion's multibody ZMP (None for a designed one, or when the
    sampling is not uniform enough or too slow to filter)."""
    if m.label != "measured" or m.t_ns.shape[0] < 16:
        return None
    dt = np.diff(m.t_ns)
    h = float(np.median(dt))
    if np.max(np.abs(dt - h)) > 0.01 * h or 0.5 * names.NS_PER_S / h <= ZMP_CUTOFF_HZ:
        return None
    return ZMP_CUTOFF_HZ


def _stream_zmp_designed(ctx: _Ctx, d: _Motion) -> None:
    from impactlog import dynamics

    if d.t_ns.shape[0] <= 4:
        return
    z = np.asarray(dynamics.zmp_multibody(ctx.robot, d.t_ns / names.NS_PER_S, d.q, d.base))
    _points(ctx, E.ZMP_DESIGNED, d.t_ns, z, ZMP_COLORS["designed"], 0.010, "ZMP (designed)")
    for a, axis in enumerate("xy"):
        ctx.scalars(f"{E.zmp_plot(axis)}/designed", d.t_ns, z[:, a], [f"ZMP designed {axis}"], [ZMP_COLORS["designed"]])


# --- joints, tool, limits -------------------------------------------------------------------------
def _present_cols(q: np.ndarray, sel: np.ndarray) -> np.ndarray:
    """``q[:, sel]``, without a copy when ``sel`` is every column."""
    return q if sel.shape[0] == q.shape[1] else q[:, sel]


def _stream_joints(ctx: _Ctx, m: _Motion | None, d: _Motion | None) -> None:
    jn = list(ctx.robot.joint_names)
    if m is not None:
        sel = np.flatnonzero(m.present)
        ctx.scalars(E.JOINTS_MEASURED, m.t_ns, _present_cols(m.q, sel), [f"{jn[i]} measured" for i in sel])
    if d is not None:
        sel = np.flatnonzero(d.present)
        ctx.scalars(E.JOINTS_DESIGNED, d.t_ns, _present_cols(d.q, sel), [f"{jn[i]} {d.label}" for i in sel])
    if m is not None and d is not None:
        sel = np.flatnonzero(np.asarray(m.present) & np.asarray(d.present))
        if not sel.size:
            return
        if d.t_ns.shape == m.t_ns.shape and np.array_equal(d.t_ns, m.t_ns):  # e.g. q_ref of the same log
            t_err, err = m.t_ns, _present_cols(d.q, sel) - _present_cols(m.q, sel)
        else:
            inside = (m.t_ns >= d.t_ns[0]) & (m.t_ns <= d.t_ns[-1])
            if not inside.any():
                return
            des = Signal("d", d.t_ns, d.q[:, sel], tuple(jn[i] for i in sel))
            t_err = m.t_ns[inside]
            err = des.resample(t_err, method="linear").values - m.q[inside][:, sel]
        ctx.scalars(E.JOINTS_ERROR, t_err, err, [f"{jn[i]} error" for i in sel])


def _stream_tool(ctx: _Ctx, m: _Motion) -> None:
    from impactlog import kinematics

    if m.dq is None:
        return
    for tool in ctx.robot.tools.values():
        v = np.asarray(kinematics.frame_velocity(ctx.robot, tool.frame, m.q, m.dq, m.base))
        speed = np.linalg.norm(v[:, :3], axis=1)
        ctx.scalars(
            f"{E.TOOL_SPEED}/{tool.name}",
            m.t_ns,
            np.column_stack([speed, v[:, :3]]),
            [f"{tool.name} speed", f"{tool.name} vx", f"{tool.name} vy", f"{tool.name} vz"],
            [(255, 255, 255), (230, 80, 80), (80, 200, 80), (80, 120, 255)],
        )


def _stream_velocity_limits(ctx: _Ctx, m: _Motion) -> None:
    if m.dq is None:
        return
    limit = np.asarray(ctx.robot.velocity_limit, dtype=np.float64)
    sel = np.flatnonzero(np.asarray(m.present) & np.isfinite(limit) & (limit > 0))
    if not sel.size:
        return
    jn = list(ctx.robot.joint_names)
    ratio = m.dq[:, sel] / limit[sel]
    ctx.scalars(f"{E.JOINT_VELOCITY}/{m.label}", m.t_ns, ratio, [f"{jn[i]} dq/limit" for i in sel])
    ones = np.ones((2, 2))
    ctx.scalars(
        f"{E.JOINT_VELOCITY}/limits",
        m.t_ns[[0, -1]],
        ones * [1.0, -1.0],
        ["+limit", "-limit"],
        [(255, 60, 60), (255, 60, 60)],
    )


# --- events ---------------------------------------------------------------------------------------
def _stream_events(ctx: _Ctx, trial: Trial, m: _Motion) -> None:
    from impactlog import kinematics

    ev = trial.get(names.EVENTS)
    if ev is None or ev.rows == 0:
        return
    codes = ev.attrs.get("codes", [])
    code_col = ev.column("code").astype(int)
    dur = ev.column("duration_s") if "duration_s" in ev.columns else np.zeros(ev.rows)
    labels = [
        str(codes[c])
        if isinstance(codes, Sequence) and 0 <= c < len(codes)
        else str(codes.get(str(c), c))
        if isinstance(codes, Mapping)
        else str(c)
        for c in code_col
    ]
    # state timeline: one lane per kind of event, its name from the start to the end (at least
    # EVENT_MARKER_S, so that an instantaneous event shows); at equal times a clear comes first
    t0 = ev.t_ns
    t1 = t0 + np.maximum(np.round(dur * names.NS_PER_S).astype(np.int64), int(EVENT_MARKER_S * names.NS_PER_S))
    lab_arr = np.array(labels, dtype=object)
    for label in dict.fromkeys(labels):
        sel = np.flatnonzero(lab_arr == label)
        times = np.concatenate([t0[sel], t1[sel]])
        is_start = np.concatenate([np.ones(sel.size, int), np.zeros(sel.size, int)])
        order = np.lexsort((is_start, times))
        path = f"{E.EVENT_STATE}/{label}"
        ctx.rec.send_columns(
            path,
            indexes=ctx.index(times[order]),
            columns=rr.StateChange.columns(state=[label] * sel.size).partition(is_start[order]),
        )
        ctx.entities[path] = int(times.shape[0])
    ctx.rec.send_columns(
        E.EVENT_LOG,
        indexes=ctx.index(t0),
        columns=rr.TextLog.columns(text=[f"{lab} ({d * 1e3:.1f} ms)" for lab, d in zip(labels, dur, strict=True)]),
    )
    ctx.entities[E.EVENT_LOG] = ev.rows
    # markers at the tool (else at the base) for the short events (impacts), from their start to their end
    short = np.flatnonzero(dur <= EVENT_MARKER_MAX_S)
    if short.size == 0:
        return
    tools = list(ctx.robot.tools.values())
    q, base = _on_clock(m, t0[short])
    pos = kinematics.frame_pose(ctx.robot, tools[0].frame, q, base)[:, :3, 3] if tools else base[:, :3]
    shown_ns = np.maximum(np.round(dur[short] * names.NS_PER_S).astype(np.int64), int(EVENT_MARKER_S * names.NS_PER_S))
    mt = np.concatenate([t0[short], t0[short] + shown_ns])
    order = np.argsort(mt, kind="stable")
    show = np.concatenate([np.ones(short.size, bool), np.zeros(short.size, bool)])[order]
    idx = np.concatenate([np.arange(short.size), np.arange(short.size)])[order][show]
    ctx.rec.log(E.EVENT_MARKERS, rr.Points3D.from_fields(colors=[EVENT_COLOR], radii=0.025), static=True)
    ctx.rec.send_columns(
        E.EVENT_MARKERS,
        indexes=ctx.index(mt[order]),
        columns=rr.Points3D.columns(positions=pos[idx], labels=[labels[short[i]] for i in idx]).partition(
            show.astype(int)
        ),
    )
    ctx.entities[E.EVENT_MARKERS] = int(mt.shape[0])


# --- the task's scene -----------------------------------------------------------------------------
WALL_RGB = (200, 200, 185)
BLOCK_RGB = (222, 184, 135)
NAIL_RGB = (170, 175, 185)
NAIL_LENGTH_M = 0.045
"""Length of the drawn nail, head included [m] (2.5 x 45 mm, as ``impactlog.simulate.scene``)."""
WALL_PANEL_M = 0.6
"""Side of the piece of wall drawn around the nail [m] (the simulated wall is 3 m x 2.4 m: drawn whole,
it stands between the camera and the robot and shows only as two stray edges)."""
NAIL_DEPTH_SIGNAL = "nail_depth"
"""The simulator's signal of how far the nail was driven [m] (``simulate.scene.NAIL_DEPTH_SENSOR``)."""


def _stream_scene(ctx: _Ctx, trial: Trial) -> bool:
    """The wall, balsa block and nail a simulated trial states in ``meta["scene"]`` (``NailScene``'s
    fields); the nail moves by the trial's ``nail_depth`` signal. Returns whether a scene was drawn.

    The geometry follows ``impactlog.simulate.scene.add_scene`` (block face = nail point + head
    thickness + protrusion, wall behind the block); it is recomputed here rather than imported
    because importing ``impactlog.simulate`` loads MuJoCo (0.8 s before the viewer shows anything).
    """
    spec = trial.meta.get("scene") if isinstance(trial.meta, Mapping) else None
    if not isinstance(spec, Mapping) or spec.get("nail_point") is None:
        return False
    try:
        px, py, pz = (float(v) for v in spec["nail_point"])
        head_t = float(spec.get("head_thickness_m", 0.0015))
        head_d = float(spec.get("head_diameter_m", 0.006))
        shank_d = float(spec.get("shank_diameter_m", 0.0025))
        protrusion = float(spec.get("protrusion_m", 0.010))
        wall_t = float(spec.get("wall_thickness_m", 0.02))
        bx, by, bz = (float(v) for v in spec.get("block_size_m", (0.05, 0.10, 0.10)))
    except (TypeError, ValueError) as exc:
        ctx.notes.append(f"scene in the trial's meta not drawn: {exc} (found {dict(spec)})")
        return False
    has_nail = bool(spec.get("nail", True))
    block_face_x = px + head_t + protrusion
    wall_face_x = block_face_x + bx  # the wall stays where the block's back is, with or without the nail
    rec = ctx.rec
    rec.log(
        E.SCENE_WALL,
        rr.Boxes3D(
            centers=[[wall_face_x + wall_t / 2, py, pz]],
            half_sizes=[[wall_t / 2, WALL_PANEL_M / 2, WALL_PANEL_M / 2]],
            colors=[WALL_RGB],
            radii=0.002,
            fill_mode="majorwireframe",
            labels=["wall"],
            show_labels=False,
        ),
        static=True,
    )
    if not has_nail:
        return True
    rec.log(
        E.SCENE_BLOCK,
        rr.Boxes3D(
            centers=[[block_face_x + bx / 2, py, pz]],
            half_sizes=[[bx / 2, by / 2, bz / 2]],
            colors=[BLOCK_RGB],
            fill_mode="solid",
            labels=["balsa block"],
            show_labels=False,
        ),
        static=True,
    )
    # head then shank, along +x (cylinders lie along their local z: +90 deg about y)
    shank = NAIL_LENGTH_M - head_t
    rec.log(
        f"{E.SCENE_NAIL}/parts",
        rr.Cylinders3D(
            lengths=[head_t, shank],
            radii=[head_d / 2, shank_d / 2],
            centers=[[px + head_t / 2, py, pz], [px + head_t + shank / 2, py, pz]],
            rotation_axis_angles=[rr.RotationAxisAngle(axis=[0.0, 1.0, 0.0], degrees=90.0)] * 2,
            colors=[NAIL_RGB],
            fill_mode="solid",
            labels=["nail head", "nail"],
            show_labels=False,
        ),
        static=True,
    )
    depth = trial.get(NAIL_DEPTH_SIGNAL)
    if depth is not None and depth.rows and depth.values.shape[1] >= 1:
        tr = np.zeros((depth.rows, 3))
        tr[:, 0] = np.nan_to_num(depth.values[:, 0])
        ctx.send(E.SCENE_NAIL, depth.t_ns, lambda tr: [_vec_column(rr.Transform3D.descriptor_translation(), tr)], tr=tr)
    return True


# --- the rest -------------------------------------------------------------------------------------
def _stream_other(ctx: _Ctx, trial: Trial, *, drawn_as_design: str | None = None) -> None:
    """Every signal not drawn above, under its own name, one series per column."""
    consumed = {names.Q, names.EVENTS, drawn_as_design}
    for sig in trial:
        if sig.name in consumed or sig.name.startswith(names.WRENCH_PREFIX) and _has_sensor(ctx, sig.name):
            continue
        if sig.rows == 0:
            continue
        ctx.scalars(E.signal_plot(sig.name), sig.t_ns, sig.values, [f"{sig.name} {c}" for c in sig.columns])


def _has_sensor(ctx: _Ctx, name: str) -> bool:
    s = ctx.robot.sensors.get(name[len(names.WRENCH_PREFIX) :])
    return s is not None and s.kind == "force"


def _log_notes(ctx: _Ctx, measured: Trial | None, designed: Trial | None, fs: float, ts: float) -> None:
    lines = ["# impactlog recording", ""]
    for label, t in (("measured", measured), ("designed", designed)):
        if t is not None:
            lines.append(
                f"* **{label}** ({t.role}): {', '.join(t.sources) or 'in memory'}, "
                f"{t.duration_s:.3f} s, {len(t)} signals"
            )
    lines.append(f"* robot: {ctx.robot.name}")
    lines.append(f"* force arrows {fs:g} m/N, torque arrows {ts:g} m/(N m)")
    lines += [f"* {n}" for n in ctx.notes]
    for t in (measured, designed):
        if t is not None:
            lines += [f"* note: {n}" for n in t.notes]
    ctx.rec.log(E.NOTES, rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN), static=True)
