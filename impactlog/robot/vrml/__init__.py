"""OpenHRP VRML97 robot models: read the ``Humanoid``/``Joint``/``Segment`` tree, export a URDF + meshes.

The OpenHRP model format (OpenHRP3, hrpsys-base, Choreonoid) is VRML97 with a few PROTOs:

- ``Humanoid``: the robot; ``humanoidBody`` holds the root ``Joint``.
- ``Joint``: a link frame (``translation`` + ``rotation`` in the parent's frame) and the joint that
  moves it: ``jointType`` ``free`` (root only), ``fixed``, ``rotate`` or ``slide`` about/along
  ``jointAxis`` (a vector, or ``"X"``/``"Y"``/``"Z"`` in old files), ``jointId`` (the joint's index in
  the controller's angle vector, i.e. the column of a ``.pos`` file), limits ``llimit ulimit`` [rad or m]
  and ``lvlimit uvlimit`` [rad/s or m/s].
- ``Segment``: a rigid body of the link: ``mass`` [kg], ``centerOfMass`` [m] and ``momentsOfInertia``
  [kg m^2] (about the CoM, 3x3 row-major), in the frame where the Segment sits (Transforms between a
  Joint and its Segments are applied); its ``children`` are the visual shapes.
- Sensors as frames on their link: ``ForceSensor``, ``Gyro``, ``AccelerationSensor``,
  ``VisionSensor`` (cameras), ``RangeSensor``, ``PressureSensor``.

OpenHRP semantics are followed where they differ from plain VRML: a Joint's frame is ``translation``
and ``rotation`` only (its ``center``, ``scale`` and ``scaleOrientation`` are ignored by OpenHRP and
Choreonoid; non-default values are reported in :attr:`VrmlModel.notes`). Joint and link names are the
Joint's ``DEF`` name, as in hrpsys and Choreonoid. Unbounded limits (empty ``llimit``...) are +-inf in
the model and ``+-1.7976931348623157e308`` (the largest double, Pinocchio's own "unbounded") in the URDF.

Usage::

    from impactlog.robot.vrml import read_vrml, export_urdf
    model = read_vrml("sample.wrl")        # VrmlModel: joints, sensors, visuals, masses
    model.joint_names                      # movable joints in jointId order (the .pos column order)
    poses = model.forward_kinematics(q)    # link name -> (n, 4, 4), numpy only
    urdf = export_urdf("sample.wrl", "out/")  # out/sample.urdf + out/meshes/*.obj
"""

from __future__ import annotations

from impactlog.robot.vrml.cache import EXPORT_VERSION, cache_dir, load_vrml
from impactlog.robot.vrml.export import export_urdf, mapping_text, urdf_text
from impactlog.robot.vrml.model import (
    JOINT_TYPES,
    SENSOR_KINDS,
    UNBOUNDED,
    VrmlJoint,
    VrmlModel,
    VrmlSensor,
    VrmlVisual,
)
from impactlog.robot.vrml.reader import read_vrml
from impactlog.robot.vrml.soles import VrmlSole, find_soles

__all__ = [
    "EXPORT_VERSION",
    "JOINT_TYPES",
    "SENSOR_KINDS",
    "UNBOUNDED",
    "VrmlJoint",
    "VrmlModel",
    "VrmlSensor",
    "VrmlSole",
    "VrmlVisual",
    "cache_dir",
    "export_urdf",
    "find_soles",
    "load_vrml",
    "mapping_text",
    "read_vrml",
    "urdf_text",
]
