"""Edits of the robot's URDF before MuJoCo loads it: a wrist F/T sensor between wrist and hand.

On HRP-2 the 6-axis wrist sensor sits between the wrist pitch joint and the hand, so it measures the
hand, the gripper and whatever the hand holds, not the wrist. A URDF that names the sensor frame as a
massless link fixed on the wrist link (tetsu's ``rhsensor`` on ``RARM_LINK5``) has one body for both
sides. ``split_at_sensor`` cuts that link at the sensor frame into the wrist part (the link, with its
joint) and a new hand link ``<link>_hand`` whose frame is the sensor frame and which carries:

- the collision solids on the distal side of the sensor plane (the plane through the sensor origin,
  normal = the sensor's z axis, the side away from the link's joint), and their share of the link's
  mass (by volume, uniform density);
- every child link of the wrist link (the gripper, tools such as the hammer) and the sensor link.

The total mass and centre of mass are kept: the hand part's mass is at its solids' centroid with their
inertia; the wrist part keeps the rest, its CoM moved so that the total CoM is the link's, and the
link's inertia scaled by its mass fraction (an approximation: the inertia of the real parts is not
public either).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

HAND_SUFFIX = "_hand"


def _floats(text: str | None, n: int) -> np.ndarray:
    v = np.zeros(n) if not text else np.array([float(x) for x in text.split()], dtype=np.float64)
    return v if v.shape == (n,) else np.zeros(n)


def _origin(e: ET.Element | None) -> pin.SE3:
    if e is None:
        return pin.SE3.Identity()
    return pin.SE3(pin.rpy.rpyToMatrix(_floats(e.get("rpy"), 3)), _floats(e.get("xyz"), 3))


def _set_origin(parent: ET.Element, m: pin.SE3) -> None:
    o = parent.find("origin")
    if o is None:
        o = ET.Element("origin")
        parent.insert(0, o)
    o.set("xyz", " ".join(f"{v:.12g}" for v in m.translation))
    o.set("rpy", " ".join(f"{v:.12g}" for v in pin.rpy.matrixToRpy(m.rotation)))


def _solid(geometry: ET.Element | None) -> tuple[float, np.ndarray] | None:
    """(volume [m^3], inertia per unit mass in the solid's frame (3, 3)) of a URDF primitive."""
    if geometry is None:
        return None
    box, cyl, sph = geometry.find("box"), geometry.find("cylinder"), geometry.find("sphere")
    if box is not None:
        a, b, c = _floats(box.get("size"), 3)
        return a * b * c, np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) / 12.0
    if cyl is not None:
        r, h = float(cyl.get("radius", 0)), float(cyl.get("length", 0))
        t = (3 * r * r + h * h) / 12.0
        return np.pi * r * r * h, np.diag([t, t, r * r / 2])
    if sph is not None:
        r = float(sph.get("radius", 0))
        return 4.0 / 3.0 * np.pi * r**3, np.eye(3) * 0.4 * r * r
    return None


def split_at_sensor(root: ET.Element, sensor_link: str) -> str | None:
    """Cut the link that carries the massless sensor link ``sensor_link`` at the sensor frame (see the
    module docstring). Returns the new hand link's name, or None when the URDF does not have that shape
    (the sensor is not a massless leaf on a fixed joint, or the parent link has no mass)."""
    links = {e.get("name"): e for e in root.findall("link")}
    joints = root.findall("joint")
    fixed = [j for j in joints if (c := j.find("child")) is not None and c.get("link") == sensor_link]
    if len(fixed) != 1 or fixed[0].get("type") != "fixed" or sensor_link not in links:
        return None
    sj = fixed[0]
    if links[sensor_link].find("inertial") is not None:
        return None
    if any((p := j.find("parent")) is not None and p.get("link") == sensor_link for j in joints):
        return None
    parent_el = sj.find("parent")
    parent = parent_el.get("link") if parent_el is not None else None
    if parent is None or parent not in links:
        return None
    plink = links[parent]
    inertial = plink.find("inertial")
    mass_el = inertial.find("mass") if inertial is not None else None
    if inertial is None or mass_el is None:
        return None
    m_total = float(mass_el.get("value", 0))
    com_total = _origin(inertial.find("origin")).translation
    sensor = _origin(sj.find("origin"))  # sensor frame in the parent link
    normal = sensor.rotation[:, 2]
    joint_side = np.sign(normal @ (np.zeros(3) - sensor.translation)) or 1.0

    hand_name = f"{parent}{HAND_SUFFIX}"
    hand = ET.SubElement(root, "link", name=hand_name)
    # collision solids on the distal side go to the hand (in the sensor frame)
    vols, hand_solids = 0.0, []
    for c in list(plink.findall("collision")):
        o = _origin(c.find("origin"))
        s = _solid(c.find("geometry"))
        v = s[0] if s is not None else 0.0
        vols += v
        if np.sign(normal @ (o.translation - sensor.translation)) != joint_side:
            plink.remove(c)
            _set_origin(c, sensor.actInv(o))
            hand.append(c)
            if s is not None:
                hand_solids.append((v, o, s[1]))
    v_hand = sum(v for v, _, _ in hand_solids)
    if vols > 0 and v_hand > 0 and m_total > 0:
        m_hand = m_total * v_hand / vols
        c_hand = sum(v * o.translation for v, o, _ in hand_solids) / v_hand  # parent frame
        inertia = np.zeros((3, 3))
        for v, o, unit in hand_solids:
            m = m_hand * v / v_hand
            r = o.translation - c_hand
            inertia += m * (o.rotation @ unit @ o.rotation.T) + m * (r @ r * np.eye(3) - np.outer(r, r))
        m_wrist = m_total - m_hand
        c_wrist = (m_total * com_total - m_hand * c_hand) / m_wrist
        _set_origin(inertial, pin.SE3(_origin(inertial.find("origin")).rotation, c_wrist))
        mass_el.set("value", f"{m_wrist:.12g}")
        iel = inertial.find("inertia")
        if iel is not None:
            for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
                iel.set(k, f"{float(iel.get(k, 0)) * m_wrist / m_total:.12g}")
        # the hand's inertial, in the sensor frame
        i_s = sensor.rotation.T @ inertia @ sensor.rotation
        hi = ET.SubElement(hand, "inertial")
        _set_origin(hi, pin.SE3(np.eye(3), sensor.actInv(c_hand)))
        ET.SubElement(hi, "mass", value=f"{m_hand:.12g}")
        ET.SubElement(
            hi,
            "inertia",
            ixx=f"{i_s[0, 0]:.12g}",
            iyy=f"{i_s[1, 1]:.12g}",
            izz=f"{i_s[2, 2]:.12g}",
            ixy=f"{i_s[0, 1]:.12g}",
            ixz=f"{i_s[0, 2]:.12g}",
            iyz=f"{i_s[1, 2]:.12g}",
        )
    # the hand link hangs on the wrist link at the sensor frame; the wrist's children move onto it
    hj = ET.SubElement(root, "joint", name=f"{hand_name}_joint", type="fixed")
    ET.SubElement(hj, "parent", link=parent)
    ET.SubElement(hj, "child", link=hand_name)
    _set_origin(hj, sensor)
    for j in joints:
        p = j.find("parent")
        if p is None or p.get("link") != parent:
            continue
        p.set("link", hand_name)
        _set_origin(j, sensor.actInv(_origin(j.find("origin"))))
    return hand_name
