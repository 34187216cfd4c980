"""The soles of an OpenHRP VRML robot: the lowest flat faces of the foot links, as rectangles."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impactlog.robot.vrml.geometry import _homogeneous
from impactlog.robot.vrml.model import VrmlModel, VrmlVisual
from impactlog.robot.vrml.triangulation import _primitive_mesh


@dataclass(frozen=True, eq=False)
class VrmlSole:
    """A sole frame found from a foot link's geometry (OpenHRP files do not declare soles).

    Attributes:
        name: ``rsole`` or ``lsole``.
        link: The foot link.
        pose: (4, 4) sole frame in the link frame: at the centre of the foot's lowest face, axes of the link.
        corners: (4, 3) rectangle of that face in the sole frame, counter-clockwise seen from above [m].
        sensor: The foot's force sensor (``rfsensor``/``lfsensor`` or the one on that link), or None.
    """

    name: str
    link: str
    pose: np.ndarray
    corners: np.ndarray
    sensor: str | None


def find_soles(model: VrmlModel, *, tolerance_m: float = 1e-3) -> tuple[VrmlSole, ...]:
    """Sole frames of the two feet, from the geometry of the leaf links of the legs.

    The right (left) foot is the link carrying ``rfsensor`` (``lfsensor``) if the model has it, else the
    leaf of the joint chain whose names start with ``R``/``L`` and contain ``LEG``. The sole is the lowest
    face of the foot's visual shapes in the link frame (vertices within ``tolerance_m`` of the lowest one):
    its bounding rectangle gives the corners and its centre the frame origin. A heuristic: it assumes the
    foot link's z axis points up at q = 0, as in OpenHRP models.

    Returns:
        Zero, one or two soles (a foot without shapes has none).
    """
    children: dict[str, list[str]] = {}
    for j in model.joints:
        if j.parent is not None:
            children.setdefault(j.parent, []).append(j.name)
    out = []
    for side, sole_name, sensor_name in (("R", "rsole", "rfsensor"), ("L", "lsole", "lfsensor")):
        sensor = next((x for x in model.sensors if x.name == sensor_name), None)
        if sensor is not None:
            link = sensor.link
        else:
            legs = [
                j
                for j in model.joints
                if j.name.upper().startswith(side) and "LEG" in j.name.upper() and not children.get(j.name)
            ]
            if len(legs) != 1:
                continue
            link = legs[0].link
            sensor = next((x for x in model.sensors if x.link == link and x.kind == "force"), None)
        pts = [_shape_points(v) for v in model.visuals if v.link == link]
        if not pts:
            continue
        p = np.vstack(pts)
        low = p[p[:, 2] <= p[:, 2].min() + tolerance_m]
        (x0, y0), (x1, y1) = low[:, :2].min(axis=0), low[:, :2].max(axis=0)
        if x1 - x0 <= tolerance_m or y1 - y0 <= tolerance_m:
            continue
        c = np.array([(x0 + x1) / 2, (y0 + y1) / 2, float(p[:, 2].min())])
        hx, hy = (x1 - x0) / 2, (y1 - y0) / 2
        corners = np.array([[hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0]])
        out.append(VrmlSole(sole_name, link, _homogeneous(trans=c), corners, sensor.name if sensor else None))
    return tuple(out)


def _shape_points(v: VrmlVisual) -> np.ndarray:
    """Vertices of a visual in its link frame (primitives tessellated)."""
    verts, _ = _primitive_mesh(v)
    return verts @ v.pose[:3, :3].T + v.pose[:3, 3]
