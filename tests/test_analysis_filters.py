"""The analysis' own filters and compiled loops against independent oracles (issue 22 item 4).

``analysis.filters.median_filter`` and the Savitzky-Golay correlation replace ``scipy.ndimage`` in
``impactlog analyze`` (its import is 0.25-0.3 CPU-s of a 3-s budget): they must equal
``scipy.ndimage.median_filter`` / ``scipy.signal.savgol_filter`` here, where SciPy is the oracle. The
compiled pose loops, C (``impactlog._contacts_c``) and numba (``impactlog._contacts_kernel``), must give
Pinocchio's placements on a chain with every joint kind (aligned axes of both signs, an oblique axis, a
fixed rotation, a prismatic joint), and each other's bits on the shipped robot's chains.
"""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest
from checks import every_joint_kind_chain
from scipy.ndimage import median_filter as scipy_median
from scipy.signal import savgol_filter as scipy_savgol

from impactlog import _contacts_c, kinematics
from impactlog.analysis import filters
from impactlog.robot import load_robot


def _loops(name: str):
    if name == "c":
        loops = _contacts_c.kernel()
        if loops is None:
            pytest.skip("no working C compiler here")
        return loops
    from impactlog import _contacts_kernel

    return _contacts_kernel


@pytest.mark.parametrize("size", [1, 2, 3, 4, 7, 16, 25, 63, 64])
def test_median_filter_equals_scipy_ndimage(size: int) -> None:
    rng = np.random.default_rng(size)
    for shape in ((1,), (5,), (300,), (300, 3), (1000, 2)):
        x = rng.normal(size=shape)
        x[::17] += 40.0  # pulses the median must ignore
        x[5:9] = x[4 % len(x)]  # ties
        want = scipy_median(x, size=(size,) + (1,) * (x.ndim - 1), mode="nearest")
        got = filters.median_filter(x, size)
        assert got.shape == x.shape
        np.testing.assert_array_equal(got, want)


def test_median_filter_in_chunks_equals_whole(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(1)
    x = rng.normal(size=(2000, 3))
    want = scipy_median(x, size=(31, 1), mode="nearest")
    monkeypatch.setattr(filters, "MEDIAN_CHUNK", 31 * 3 * 7)  # 7 rows at a time
    np.testing.assert_array_equal(filters.median_filter(x, 31), want)


def test_savgol_correlation_equals_scipy_signal() -> None:
    rng = np.random.default_rng(2)
    x = np.cumsum(rng.normal(size=(5000, 3)), axis=0)
    for w in (5, 11, 251, 4999):
        for d in (0, 1):
            want = scipy_savgol(x, w, 2, deriv=d, delta=0.001, axis=0, mode="interp")
            got = filters.savgol_filter(x, w, 2, deriv=d, delta=0.001)
            scale = np.abs(want).max()
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("loops", ["c", "numba"])
def test_compiled_chain_poses_equal_pinocchio(loops: str) -> None:
    """``poses`` / ``bases`` / ``relative`` / ``rotations`` on an every-kind chain against Pinocchio's
    frame placements (and the base, relative pose and orientations built from them)."""
    from impactlog.spatial import matrix_to_quat

    k = _loops(loops)
    model, c = every_joint_kind_chain()
    data = model.createData()
    rng = np.random.default_rng(3)
    q = rng.uniform(-1.5, 1.5, size=(200, 6))
    want = np.empty((len(q), 4, 4))
    for i, qi in enumerate(q):
        pin.framesForwardKinematics(model, data, qi)
        want[i] = data.oMf[model.getFrameId("tip")].homogeneous
    got = np.empty_like(want)
    k.poses(q, *c, got)
    np.testing.assert_allclose(got, want, atol=1e-12)

    world = np.eye(4)
    world[:3, :3] = pin.utils.rotate("z", 0.4)
    world[:3, 3] = [0.5, -0.2, 0.0]
    base = np.empty((len(q), 7))
    k.bases(q, *c, world, base)
    pose = world @ np.linalg.inv(want)
    np.testing.assert_allclose(base[:, :3], pose[:, :3, 3], atol=1e-12)
    np.testing.assert_allclose(base[:, 3:], matrix_to_quat(pose[:, :3, :3]), atol=1e-12)

    # the tip relative to itself at a shifted sample order: D = inv(A) B with B the next sample's pose
    q2 = np.c_[q, np.roll(q, -1, axis=0)]
    cb = c._replace(cols=c.cols + 6)
    dp, d22, turn = np.empty((len(q), 3)), np.empty(len(q)), np.empty(len(q) - 1)
    k.relative(q2, *c, *cb, dp, d22, turn)
    d = np.linalg.inv(want) @ np.roll(want, -1, axis=0)
    np.testing.assert_allclose(dp, d[:, :3, 3], atol=1e-12)
    np.testing.assert_allclose(d22, d[:, 2, 2], atol=1e-12)
    np.testing.assert_allclose(turn, (np.einsum("nij,nij->n", d[1:, :3, :3], d[:-1, :3, :3]) - 1) / 2, atol=1e-12)

    # orientations on given base rotations, and feet flat on the chain itself as the "sole"
    base_r = np.ascontiguousarray(np.repeat(pin.utils.rotate("y", 0.25)[None], len(q), axis=0))
    out = np.empty((len(q), 3, 3))
    k.rotations(q, *c[:6], c.place_r, tuple(c[:6]), c.place_r, np.eye(3), base_r, out)
    np.testing.assert_allclose(out, base_r @ want[:, :3, :3], atol=1e-12)
    target = np.ascontiguousarray(pin.utils.rotate("x", -0.1))
    k.rotations(q, *c[:6], c.place_r, tuple(c[:6]), c.place_r, target, np.empty((0, 3, 3)), out)
    np.testing.assert_allclose(out, np.repeat(target[None], len(q), axis=0), atol=1e-12)


def test_c_loops_equal_numba_loops_bit_for_bit() -> None:
    """The C loops and the numba loops on the shipped robot's soles and wrist sensor, C- and
    Fortran-order joints, a given base and feet flat: the same bits."""
    c, nb = _loops("c"), _loops("numba")
    robot = load_robot()
    rng = np.random.default_rng(4)
    q = robot.half_sitting() + rng.normal(scale=0.3, size=(3000, len(robot.half_sitting())))
    ca = kinematics.chain_arrays(robot, robot.soles["rsole"].frame)
    cb = kinematics.chain_arrays(robot, robot.soles["lsole"].frame)
    cw = kinematics.chain_arrays(robot, robot.sensors["rhsensor"].frame)
    home = np.ascontiguousarray(kinematics._sole_home(robot, robot.soles["lsole"].frame))
    base_r = np.ascontiguousarray(np.repeat(home[None, :3, :3], len(q), axis=0))
    for qq in (np.ascontiguousarray(q), np.asfortranarray(q)):
        m = len(qq)
        got = []
        for k in (c, nb):
            dp, d22, turn = np.empty((m, 3)), np.empty(m), np.empty(m - 1)
            k.relative(qq, *ca, *cb, dp, d22, turn)
            pose, base = np.empty((m, 4, 4)), np.empty((m, 7))
            k.poses(qq, *cb, pose)
            k.bases(qq, *cb, home, base)
            flat, given = np.empty((m, 3, 3)), np.empty((m, 3, 3))
            k.rotations(
                qq, *cw[:6], cw.place_r, tuple(cb[:6]), cb.place_r, home[:3, :3].copy(), np.empty((0, 3, 3)), flat
            )
            k.rotations(qq, *cw[:6], cw.place_r, tuple(cw[:6]), cw.place_r, np.eye(3), base_r, given)
            got.append((dp, d22, turn, pose, base, flat, given))
        for a, b in zip(*got, strict=True):
            assert a.view(np.int64).tolist() == b.view(np.int64).tolist()


def test_c_build_failure_is_remembered(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A source the compiler rejects gives None (the callers take numba's loops), once: the failure is
    kept in the cache, so the next run does not compile again; a good source builds once and loads."""
    from impactlog import _native

    monkeypatch.setenv("IMPACTLOG_CACHE_DIR", str(tmp_path / "cache"))
    if _native.compiler() is None:
        pytest.skip("no C compiler here")
    bad = tmp_path / "bad.c"
    bad.write_text("int f(void) { return }\n")
    assert _native.shared_library(bad, "kernels") is None
    assert len(list((tmp_path / "cache" / "kernels").glob("bad-*.failed"))) == 1
    monkeypatch.setenv("CC", "/bin/false")  # a second attempt would fail differently: it is not made
    assert _native.shared_library(bad, "kernels") is None
    monkeypatch.delenv("CC")
    good = tmp_path / "good.c"
    good.write_text("#include <math.h>\ndouble il_twice(double x) { return 2.0 * sqrt(x); }\n")
    lib = _native.shared_library(good, "kernels")
    assert lib is not None
    import ctypes

    lib.il_twice.argtypes, lib.il_twice.restype = [ctypes.c_double], ctypes.c_double
    assert lib.il_twice(16.0) == 8.0
    assert len(list((tmp_path / "cache" / "kernels").glob("good-*.so"))) == 1
    monkeypatch.setenv("IMPACTLOG_KERNELS", "numba")
    assert _contacts_c.kernel() is None


def test_row_norms_equal_numpy_linalg_norm_bit_for_bit() -> None:
    from impactlog.spatial import row_norms

    rng = np.random.default_rng(5)
    for shape in ((0, 3), (1, 1), (50, 2), (5000, 3), (300, 6)):
        x = rng.normal(size=shape) * rng.choice([1e-200, 1.0, 1e160], size=shape)
        x[::7, :1] = np.nan
        x[::11, -1:] = -np.inf
        want = np.linalg.norm(x, axis=1)
        got = row_norms(x)
        assert got.shape == want.shape
        assert got.view(np.int64).tolist() == want.view(np.int64).tolist()
    with pytest.raises(ValueError, match="expected an"):
        row_norms(np.ones(3))


def test_map_blocks_in_a_forked_worker() -> None:
    """The loops' thread pool of a parent is not used by a process forked from it (its threads are not
    there: the map would wait for ever): the worker makes its own and gets the parent's result."""
    import multiprocessing as mp

    from impactlog import contacts

    if "fork" not in mp.get_all_start_methods():
        pytest.skip("no fork here")
    import time

    out = np.zeros(10)

    def fill(b0: int, b1: int) -> None:
        time.sleep(0.1)  # both threads of the pool start (a forked copy of a busy pool spawns none)
        out[b0:b1] = np.arange(b0, b1)

    contacts.map_blocks(fill, [(0, 3), (3, 5), (5, 8), (8, 10)])  # the parent's pool exists now
    ctx = mp.get_context("fork")
    with ctx.Pool(1) as pool:
        got = pool.apply_async(_forked_map).get(timeout=60)
    np.testing.assert_array_equal(got, np.arange(10.0))
    np.testing.assert_array_equal(out, np.arange(10.0))


def test_map_stream_runs_every_item_with_few_alive_and_raises() -> None:
    """``contacts.map_stream``: every item's call runs (on the loop threads with two cores) while the items
    are made one at a time, at most ``ahead`` made and not done at once; a call's error is raised after the
    running calls end."""
    import threading
    import time

    from impactlog import contacts

    lock = threading.Lock()
    alive, most, done, threads = [0], [0], [], set()

    def items():
        for k in range(12):
            with lock:
                alive[0] += 1
                most[0] = max(most[0], alive[0])
            yield k

    def call(k: int) -> None:
        time.sleep(0.01)
        with lock:
            alive[0] -= 1
            done.append(k)
            threads.add(threading.current_thread().name)

    contacts.map_stream(call, items(), ahead=2)
    assert sorted(done) == list(range(12))
    assert most[0] <= 4  # the item just made, the two waiting or running, the one whose wait ends
    if (os.cpu_count() or 1) >= 2:
        assert all(t.startswith("impactlog-loops") for t in threads)

    def bad(k: int) -> None:
        if k == 3:
            raise ZeroDivisionError

    with pytest.raises(ZeroDivisionError):
        contacts.map_stream(bad, iter(range(8)))


def test_map_blocks_inside_a_block_runs_there() -> None:
    """A map from inside a block (a loop thread: the pose loops called by a velocity run) runs in that thread,
    in order, instead of waiting for the two busy loop threads for ever."""
    from impactlog import contacts

    out = np.zeros((4, 6))

    def outer(b0: int, b1: int) -> None:
        def inner(c0: int, c1: int) -> None:
            out[b0, c0:c1] = np.arange(c0, c1) + 10 * b0

        contacts.map_blocks(inner, [(0, 2), (2, 4), (4, 6)])
        contacts.map_stream(lambda k: inner(k, k + 1), iter(range(6)))

    import threading

    # on a thread of its own with a time limit: a deadlock fails the test instead of hanging the suite
    run = threading.Thread(target=contacts.map_blocks, args=(outer, [(0, 1), (1, 2), (2, 3), (3, 4)]), daemon=True)
    run.start()
    run.join(60)
    assert not run.is_alive(), "a map inside a block waited for the busy loop threads"
    np.testing.assert_array_equal(out, np.arange(6) + 10 * np.arange(4)[:, None])


def _forked_map() -> np.ndarray:
    from impactlog import contacts

    out = np.zeros(10)

    def fill(b0: int, b1: int) -> None:
        out[b0:b1] = np.arange(b0, b1)

    contacts.map_blocks(fill, [(0, 3), (3, 7), (7, 10)])
    return out


@pytest.mark.parametrize("compiled", [True, False])
def test_lazy_contact_base_rows_equal_the_whole_base(monkeypatch: pytest.MonkeyPatch, compiled: bool) -> None:
    """``trial_base(lazy_base=True)`` of a feet-flat estimate (the DataLogger sample, its base signal
    dropped) leaves the base empty and gives any span's rows with the whole array's bits; a motion that
    switches support (the sample with its support decisions forced by a walking ZMP) is computed whole."""
    from pathlib import Path

    from impactlog import contacts, names, parsers
    from impactlog.analysis.trial_signals import joints_for_analysis

    monkeypatch.setattr(contacts, "COMPILED_MIN", 0 if compiled else 10**12)
    robot = load_robot()
    trial = parsers.read(Path(__file__).parents[1] / "sample_logs" / "nailing_datalogger" / "nailing")
    trial = trial.with_signals([s for s in trial if s.name != names.BASE])
    t_ns = trial[names.Q].t_ns
    q = joints_for_analysis(robot, trial[names.Q], t_ns)
    whole = contacts.trial_base(robot, trial, t_ns, q)
    lazy = contacts.trial_base(robot, trial, t_ns, q, lazy_base=True)
    assert whole.flat and lazy.flat and whole.rows is None and lazy.rows is not None
    assert lazy.base.shape == (0, 7) and (lazy.foot, lazy.note) == (whole.foot, whole.note)
    n = len(t_ns)
    for a, b in ((0, n), (0, 1), (n // 3, n // 3 + 77), (n - 5, n), (n - 5, n + 10)):
        got = lazy.base_rows(a, b)
        assert got.view(np.int64).tolist() == whole.base[a:b].view(np.int64).tolist()
        assert whole.base_rows(a, b) is not None and np.array_equal(whole.base_rows(a, b), whole.base[a:b])
    # a support switch: the base is computed whole (no rows by span)
    zmp = np.zeros((n, 3))
    sole_y = {s: kinematics.frame_pose(robot, robot.soles[s].frame, q[:1])[0, 1, 3] for s in ("rsole", "lsole")}
    zmp[: n // 2, 1], zmp[n // 2 :, 1] = sole_y["rsole"], sole_y["lsole"]
    t_s = (t_ns - t_ns[0]) / 1e9
    est = contacts.base_from_contacts(robot, t_s, q, zmp_ref=zmp, lazy_base=True)
    ref = contacts.base_from_contacts(robot, t_s, q, zmp_ref=zmp)
    if ref.switches:
        assert est.rows is None and np.array_equal(est.base, ref.base)
    else:  # the sample never leaves its support: rows by span again
        assert est.rows is not None and np.array_equal(est.rows(0, n), ref.base)


@pytest.mark.parametrize("shape", [(1, 3), (57,), (2000, 6), (700, 2, 3)])
@pytest.mark.parametrize("backward", [False, True])
def test_lowpass_c_loop_equals_numpy_loop_and_scipy(
    shape: tuple[int, ...], backward: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The C section loop gives the NumPy loop's bits, and both scipy.signal.sosfilt's values (from the
    steady state of the first sample met), on short spans of any column shape, forward and backward."""
    from scipy.signal import butter, sosfilt, sosfilt_zi

    if filters._c_sos2() is None:
        pytest.skip("no working C compiler here: only the NumPy loop runs")
    x = np.random.default_rng(len(shape)).standard_normal(shape) * 50 + 300
    c_route = filters.lowpass2(x, 1000.0, 25.0, backward=backward)
    monkeypatch.setenv("IMPACTLOG_KERNELS", "numba")
    numpy_route = filters.lowpass2(x, 1000.0, 25.0, backward=backward)
    assert c_route.shape == numpy_route.shape == x.shape
    assert np.array_equal(c_route, numpy_route)
    sos = butter(2, 25.0, fs=1000.0, output="sos")
    flat = (x[::-1] if backward else x).reshape(shape[0], -1)
    ref, _ = sosfilt(sos, flat, axis=0, zi=sosfilt_zi(sos)[:, :, None] * flat[0][None, None, :])
    ref = ref.reshape(shape)
    np.testing.assert_allclose(c_route, ref[::-1] if backward else ref, rtol=1e-12, atol=1e-9)
