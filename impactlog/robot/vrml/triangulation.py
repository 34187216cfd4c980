"""Shapes as triangle meshes: an IndexedFaceSet's fan triangulation and colours, primitives tessellated."""

from __future__ import annotations

from typing import Any

import numpy as np

from impactlog.errors import ParseError
from impactlog.robot.vrml.model import VrmlVisual
from impactlog.robot.vrml.parser import Node


def _faceset(geom: Node) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Points, fan-triangulated faces and vertex colours of an IndexedFaceSet.

    Colours per point (``colorPerVertex`` without ``colorIndex``) keep the shared vertices; the other
    layouts (per corner through ``colorIndex``, per face with or without it) give each triangle its own
    three vertices so that OBJ vertex colours can carry them.
    """
    coord = geom.get("coord")
    if coord is None or coord.type != "Coordinate":
        return np.zeros((0, 3)), None, None
    pts = np.asarray(coord.get("point"), dtype=np.float64).reshape(-1, 3)
    idx = np.asarray(geom.get("coordIndex"), dtype=np.int64)
    where = geom.fields["coordIndex"].loc if "coordIndex" in geom.fields else geom.loc
    if idx.size == 0:
        return pts, None, None
    _check_index(idx, len(pts), "coordIndex", "points", where)
    n_given = len(idx)
    if idx[-1] != -1:
        idx = np.append(idx, -1)
    # fan-triangulate every polygon, vectorised: element j of a polygon starting at s (j - s >= 2)
    # gives the triangle (s, j-1, j); ``corner`` holds the positions in coordIndex of its corners
    ends = idx == -1
    poly = np.cumsum(ends) - ends  # polygon number of each element
    starts = np.flatnonzero(np.r_[True, ends[:-1]])  # first element of each polygon
    pos = np.arange(len(idx)) - starts[poly]
    j = np.flatnonzero((~ends) & (pos >= 2))
    corner = np.stack([starts[poly[j]], j - 1, j], axis=1)
    if not geom.get("ccw"):
        corner = corner[:, ::-1]
    tri = idx[corner]
    cnode = geom.get("color")
    if cnode is None or cnode.type != "Color":
        return pts, tri, None
    c = np.asarray(cnode.get("color"), dtype=np.float64).reshape(-1, 3)
    cidx = np.asarray(geom.get("colorIndex"), dtype=np.int64)
    cwhere = geom.fields["colorIndex"].loc if "colorIndex" in geom.fields else cnode.loc
    n_faces = int(ends.sum())
    if geom.get("colorPerVertex"):
        if cidx.size == 0:
            return (pts, tri, c) if len(c) >= len(pts) else (pts, tri, None)
        if len(cidx) not in (n_given, len(idx)):
            raise ParseError(
                f"malformed field 'colorIndex': per-vertex colour indices must follow coordIndex "
                f"({n_given} entries), found {len(cidx)} at {cwhere}"
            )
        cidx = np.append(cidx, -1) if len(cidx) < len(idx) else cidx
        per_corner = cidx[corner]
    else:
        per_face = np.arange(n_faces) if cidx.size == 0 else cidx
        if len(per_face) < n_faces:
            raise ParseError(
                f"malformed IndexedFaceSet: {n_faces} faces but {len(per_face)} "
                f"{'colours' if cidx.size == 0 else 'colorIndex entries'} (colorPerVertex FALSE) at {cwhere}"
            )
        per_corner = np.repeat(per_face[poly[j]][:, None], 3, axis=1)
    _check_index(per_corner.ravel(), len(c), "colorIndex", "colours", cwhere, allow_end=False)
    verts = pts[tri].reshape(-1, 3)
    return verts, np.arange(len(verts)).reshape(-1, 3), c[per_corner].reshape(-1, 3)


def _check_index(idx: np.ndarray, n: int, what: str, of: str, where: Any, *, allow_end: bool = True) -> None:
    low = -1 if allow_end else 0
    bad = idx[(idx < low) | (idx >= n)]
    if bad.size:
        end = ", -1 ends a face" if allow_end else ""
        raise ParseError(
            f"malformed field {what!r}: index {int(bad[0])} is out of range for {n} {of} "
            f"(valid 0..{n - 1}{end}) at {where}"
        )


def _primitive_mesh(v: VrmlVisual) -> tuple[np.ndarray, np.ndarray]:
    # trimesh (~1.2 s): only when a VRML shape is meshed
    import trimesh

    if v.kind == "box":
        m = trimesh.creation.box(extents=v.size)
    elif v.kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=3, radius=v.size[0])
    elif v.kind == "cylinder":
        m = trimesh.creation.cylinder(radius=v.size[0], height=v.size[1], sections=32)
    elif v.kind == "cone":
        m = trimesh.creation.cone(radius=v.size[0], height=v.size[1], sections=32)
        m.apply_translation([0.0, 0.0, -v.size[1] / 2])
    else:
        assert v.vertices is not None and v.faces is not None
        return v.vertices, v.faces
    verts = np.asarray(m.vertices)
    if v.kind in ("cylinder", "cone"):  # trimesh: along z; VRML: along y. (x, y, z) -> (x, z, -y)
        verts = verts[:, [0, 2, 1]] * np.array([1.0, 1.0, -1.0])
    return verts, np.asarray(m.faces)
