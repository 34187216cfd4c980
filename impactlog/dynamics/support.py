"""The support polygon (convex hull of the sole corners in contact, per sample) and the stability
margin: the signed distance of a point to it (positive inside)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impactlog.dynamics.contact import CONTACT_FZ_N, CONTACT_HEIGHT_M, _sensor_frame, _world_poses, foot_cops
from impactlog.errors import ModelError
from impactlog.kinematics import (
    _inputs,
)
from impactlog.robot.model import RobotModel


# --- support polygon and margin ---------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SupportPolygon:
    """One convex support polygon per sample.

    Attributes:
        vertices: (n, K, 2) [m] hull vertices, counter-clockwise, NaN-padded after ``counts[i]``.
        counts: (n,) number of vertices (0 = no contact; 1 = a point; 2 = a segment).
        contact: sole name -> (n,) bool, the soles that contributed.
    """

    vertices: np.ndarray
    counts: np.ndarray
    contact: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.counts)

    def __getitem__(self, i: int) -> np.ndarray:
        """The hull of sample ``i`` as a (k, 2) array."""
        return self.vertices[i, : self.counts[i]]


_HULL_CHUNK = 16384  # samples per block (cache-sized; measured 1.5x faster than one block)
_EPS = 1e-12


def _half_hull(pts: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One monotone-chain pass (Andrew) over sorted points, vectorised across samples.

    Returns the chain (n, P, 2) and its length (n,); collinear and repeated points are popped.
    """
    n, npt, _ = pts.shape
    base = np.arange(n) * npt
    cx = np.zeros(n * npt)
    cy = np.zeros(n * npt)
    h = np.zeros(n, dtype=np.int64)
    px_all, py_all = pts[..., 0], pts[..., 1]
    for i in range(npt):
        px, py = px_all[:, i], py_all[:, i]
        active = valid[:, i]
        rows = np.nonzero(active & (h >= 2))[0]
        while rows.size:
            ia = base[rows] + h[rows] - 2
            ax, ay = cx[ia], cy[ia]
            abx, aby = cx[ia + 1] - ax, cy[ia + 1] - ay
            apx, apy = px[rows] - ax, py[rows] - ay
            cr = abx * apy - aby * apx
            tol = 1e-12 * np.hypot(abx, aby) * np.hypot(apx, apy)
            rows = rows[cr <= tol]  # these pop one point
            h[rows] -= 1
            rows = rows[h[rows] >= 2]
        act = np.nonzero(active)[0]
        k = base[act] + h[act]
        cx[k], cy[k] = px[act], py[act]
        h[act] += 1
    return np.stack([cx.reshape(n, npt), cy.reshape(n, npt)], axis=-1), h


def convex_hulls(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convex hulls of (n, P, 2) point sets (NaN = absent point), vectorised over n (P small).

    Andrew's monotone chain run on all samples at once (P steps, masked pops), in blocks of
    ``_HULL_CHUNK`` samples. Vertices are counter-clockwise from the lowest-x point, without collinear
    or repeated points: count 1 is a point, 2 a segment, 0 no point.

    Returns:
        vertices (n, P, 2) NaN-padded, counts (n,).
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 3 or pts.shape[2] != 2:
        raise ModelError(f"convex_hulls: expected (n, P, 2) points, found shape {pts.shape}")
    if pts.shape[1] == 0:
        return np.full(pts.shape, np.nan), np.zeros(len(pts), dtype=np.int64)
    if len(pts) > 1:
        # a sample whose point set equals the previous one's (feet still, contacts unchanged: most of a
        # log) gets the previous hull: hulls are computed for the distinct runs only
        a, b = pts[1:], pts[:-1]
        new = np.ones(len(pts), dtype=bool)
        new[1:] = ~np.all((a == b) | (np.isnan(a) & np.isnan(b)), axis=(1, 2))
        if not new.all():
            verts, counts = convex_hulls(pts[new])
            run = np.cumsum(new) - 1
            return verts[run], counts[run]
    if len(pts) > _HULL_CHUNK:
        parts = [_convex_hulls(pts[i : i + _HULL_CHUNK]) for i in range(0, len(pts), _HULL_CHUNK)]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    return _convex_hulls(pts)


def _convex_hulls(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n, npt, _ = pts.shape
    present = np.isfinite(pts).all(axis=2)
    key_x = np.where(present, pts[..., 0], np.inf)
    key_y = np.where(present, pts[..., 1], np.inf)
    order = np.lexsort((key_y, key_x), axis=-1)
    srt = np.take_along_axis(np.where(present[..., None], pts, 0.0), order[..., None], axis=1)
    val = np.take_along_axis(present, order, axis=1)
    lower, hl = _half_hull(srt, val)
    # the upper chain: same pass over the points in reverse order (absent points stay last)
    cnt_p = val.sum(axis=1)
    idx = np.arange(npt)[None, :]
    rev = np.where(idx < cnt_p[:, None], cnt_p[:, None] - 1 - idx, idx)
    upper, hu = _half_hull(np.take_along_axis(srt, rev[..., None], axis=1), np.take_along_axis(val, rev, axis=1))
    # hull = lower[:-1] + upper[:-1]
    nl, nu = np.maximum(hl - 1, 0), np.maximum(hu - 1, 0)
    counts = nl + nu
    counts = np.where((cnt_p > 0) & (counts == 0), 1, counts)  # one distinct point
    from_upper = idx >= nl[:, None]
    src = np.where(from_upper, idx - nl[:, None], idx).clip(0, npt - 1)
    verts = np.where(
        from_upper[..., None],
        np.take_along_axis(upper, src[..., None], axis=1),
        np.take_along_axis(lower, src[..., None], axis=1),
    )
    verts = np.where((idx < counts[:, None])[..., None], verts, np.nan)
    # a set of one repeated point: lower = upper = [a, a] -> counts 2 of the same point
    same = (counts == 2) & np.all(np.abs(verts[:, 0] - verts[:, 1 % npt]) <= 0.0, axis=1)
    verts[same, 1:] = np.nan
    counts = np.where(same, 1, counts)
    return verts, counts


def support_polygon(
    robot: RobotModel,
    q: np.ndarray,
    base: np.ndarray | None = None,
    wrenches: dict[str, np.ndarray] | None = None,
    *,
    fz_min: float = CONTACT_FZ_N,
    height_tol: float = CONTACT_HEIGHT_M,
    floor_z: float = 0.0,
    foot: str = "rsole",
    poses: dict[str, np.ndarray] | None = None,
) -> SupportPolygon:
    """Support polygon per sample: convex hull of the sole corners in contact, projected on the floor.

    Contact: a sole whose F/T sensor is in ``wrenches`` is in contact (all four corners) when its world
    vertical force exceeds ``fz_min`` [N]; otherwise each corner is in contact when it is less than
    ``height_tol`` [m] above ``floor_z`` (a tilted foot contributes its touching edge). ``poses``: world
    poses (n, 4, 4) of frames already computed for these samples (sole and sensor frames), used as given;
    the missing ones come from one recursion over their chains.
    """
    robot.require_soles("the support polygon (ZMP margin)")
    q2, b2, _ = _inputs(robot, q, base, foot)
    n = len(q2)
    frames = [s.frame for s in robot.soles.values()]
    if wrenches:
        frames += [_sensor_frame(robot, s.sensor) for s in robot.soles.values() if s.sensor in wrenches]
    at = _world_poses(robot, frames, q2, b2, poses)
    forces = {}
    if wrenches:
        cops = foot_cops(robot, q2, b2, wrenches, fz_min=fz_min, floor_z=floor_z, poses=at)
        forces = {k: v for k, v in cops.items() if k.endswith("/fz")}
    pts = []
    contact: dict[str, np.ndarray] = {}
    for sole in robot.soles.values():
        pose = at[sole.frame]
        # R c for every corner: a batched matmul (4x faster than the equivalent einsum on strided poses)
        world = np.matmul(pose[:, :3, :3], np.asarray(sole.corners, dtype=float).T).transpose(0, 2, 1)
        world = world + pose[:, None, :3, 3]
        if f"{sole.name}/fz" in forces:
            on = np.broadcast_to((forces[f"{sole.name}/fz"] > fz_min)[:, None], (n, len(sole.corners)))
        else:
            on = world[..., 2] - floor_z < height_tol
        pts.append(np.where(on[..., None], world[..., :2], np.nan))
        contact[sole.name] = np.asarray(on.any(axis=1))
    allp = np.concatenate(pts, axis=1) if pts else np.full((n, 0, 2), np.nan)
    verts, counts = convex_hulls(allp)
    return SupportPolygon(verts, counts, contact)


def zmp_margin(point_xy: np.ndarray, polygon: SupportPolygon | np.ndarray) -> np.ndarray:
    """Signed distance (n,) [m] from points to the support polygon: positive inside (distance to the
    nearest edge), zero on the boundary, negative outside (minus the distance to the polygon); NaN where
    there is no polygon or the point is NaN.

    Args:
        point_xy: (n, 2) or (n, 3) points (only x, y are used).
        polygon: a :class:`SupportPolygon` with n samples, or one (k, 2) polygon for all points (its
            convex hull is used).
    """
    p = np.asarray(point_xy, dtype=float)
    p = p[None] if p.ndim == 1 else p
    p = p[:, :2]
    n = len(p)
    if isinstance(polygon, SupportPolygon):
        if len(polygon) != n:
            raise ModelError(f"zmp_margin: {n} points but the polygon has {len(polygon)} samples")
        verts, counts = polygon.vertices, polygon.counts
    else:
        poly = np.asarray(polygon, dtype=float)
        if poly.ndim != 2 or poly.shape[1] < 2:
            raise ModelError(f"zmp_margin: expected a (k, 2) polygon, found shape {poly.shape}")
        v1, c1 = convex_hulls(poly[None, :, :2])
        verts = np.broadcast_to(v1, (n, *v1.shape[1:]))
        counts = np.broadcast_to(c1, (n,))
    out = np.full(n, np.nan)
    kmax = verts.shape[1]
    for s in range(0, n, _HULL_CHUNK):
        sl = slice(s, min(n, s + _HULL_CHUNK))
        v, c, x = verts[sl], counts[sl], p[sl]
        if kmax == 0:
            continue
        idx = np.arange(kmax)[None, :]
        nxt = np.where(c[:, None] > 0, (idx + 1) % np.maximum(c[:, None], 1), 0)
        valid = idx < c[:, None]
        a = v
        b = np.take_along_axis(v, nxt[..., None], axis=1)
        e = b - a
        length = np.hypot(e[..., 0], e[..., 1])
        rel = x[:, None, :] - a
        real_edge = valid & (length > _EPS)
        with np.errstate(invalid="ignore", divide="ignore"):
            line = (e[..., 0] * rel[..., 1] - e[..., 1] * rel[..., 0]) / length
            t = np.clip((rel * e).sum(-1) / (length**2), 0.0, 1.0)
        t = np.where(real_edge, t, 0.0)
        near = a + t[..., None] * e
        seg = np.hypot(x[:, None, 0] - near[..., 0], x[:, None, 1] - near[..., 1])
        seg = np.where(valid, seg, np.inf)
        area = c >= 3
        inside = area & np.all(np.where(real_edge, line >= 0, True), axis=1)
        line_min = np.min(np.where(real_edge, line, np.inf), axis=1)
        res = np.where(inside, line_min, -np.min(seg, axis=1))
        res = np.where(c > 0, res, np.nan)
        out[sl] = res
    return out
