"""Tests of the nailing scene: the balsa calibration, the scene's layout and its bad inputs."""

from __future__ import annotations

import mujoco
import pytest

from impactlog.errors import SimulationError
from impactlog.simulate.scene import BLOCK, NAIL_HEAD, WALL, NailScene, add_scene, free_strike


def test_free_strike_drives_the_nail_within_its_energy() -> None:
    """A free 0.44 kg head at 1.3 m/s (no arm behind it) drives the nail a few millimetres, no further than
    its kinetic energy over the smallest resistance allows, and bounces back."""
    scene = NailScene()
    r = free_strike(scene)
    energy = 0.5 * 0.44 * 1.3**2
    assert 1e-3 < r.depth_m < energy / scene.resistance_at(0.0)
    assert r.peak_force_n > scene.resistance_at(0.0)  # it moved, so the head pushed harder than the wood holds
    assert 0.001 <= r.contact_s <= 0.030
    assert r.rebound_mps < 0.0  # the hammer bounces back, it does not go on through the nail


def test_resistance_grows_with_the_embedded_length() -> None:
    """The balsa resists the nail at its point (constant) and along the embedded shank (linear in the
    embedded length); the defaults: 35 N pre-driven 35 mm, 36 N fully driven (45 mm in the wood)."""
    s = NailScene(tip_resistance_n=0.0, resistance_n_per_m=1000.0, embedded_m=0.035)
    assert s.resistance_at(0.0) == pytest.approx(35.0)
    assert s.resistance_at(0.010) == pytest.approx(45.0)  # fully driven: 45 mm in the wood
    assert s.resistance_n == pytest.approx(35.0)
    t = NailScene(tip_resistance_n=20.0, resistance_n_per_m=1000.0, embedded_m=0.035)
    assert t.resistance_at(0.010) - t.resistance_at(0.0) == pytest.approx(10.0)  # the point adds, not grows
    d = NailScene()
    assert d.resistance_at(0.0) == pytest.approx(35.0)
    assert d.resistance_at(0.010) == pytest.approx(36.0)


def test_resistance_orders_the_depth() -> None:
    """A harder wood (more resistance) and a slower blow both drive the nail less."""
    default = free_strike(NailScene()).depth_m
    hard = free_strike(NailScene(resistance_n_per_m=3000.0)).depth_m
    slow = free_strike(NailScene(), speed_mps=0.49).depth_m
    assert default > hard > 0.0
    assert 0.0 < slow < default / 2


def test_nail_stops_at_the_block() -> None:
    """A blow that drives a long nail several mm drives one with 0.3 mm left no more than 0.3 mm (the stop)."""
    free = free_strike(NailScene(), speed_mps=1.0, hammer_mass_kg=5.0).depth_m
    stopped = free_strike(NailScene(protrusion_m=0.0003), speed_mps=1.0, hammer_mass_kg=5.0).depth_m
    assert free > 0.003
    assert 0.00015 < stopped < 0.0003 + 2e-5


def test_scene_layout() -> None:
    """The nail head's face sits on P_t, the block 1.5 mm + protrusion behind it, the wall behind that."""
    scene = NailScene(nail_point=(0.5, 0.2, 1.4))
    spec = mujoco.MjSpec()
    add_scene(spec, scene)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    head = d.geom(NAIL_HEAD)
    assert head.xpos[0] - m.geom(NAIL_HEAD).size[1] == pytest.approx(0.5)  # the face on P_t
    assert head.xpos[1:] == pytest.approx([0.2, 1.4])
    block = m.geom(BLOCK)
    assert d.geom(BLOCK).xpos[0] - block.size[0] == pytest.approx(0.5 + 0.0015 + 0.010)
    assert d.geom(WALL).xpos[0] - m.geom(WALL).size[0] == pytest.approx(scene.wall_face_x)


def test_no_nail_scene_has_no_nail_and_no_block() -> None:
    """Without the nail only the floor and the wall are there."""
    spec = mujoco.MjSpec()
    add_scene(spec, NailScene().without_nail())
    m = spec.compile()
    names = {m.geom(i).name for i in range(m.ngeom)}
    assert names == {"floor", WALL}
    with pytest.raises(SimulationError, match="needs a scene with a nail"):
        free_strike(NailScene(nail=False))


def test_bad_scene_parameters() -> None:
    """Bad scene numbers are refused with the parameter's name and the value found."""
    with pytest.raises(SimulationError, match=r"resistance_n_per_m must be > 0, found -1"):
        NailScene(resistance_n_per_m=-1)
    with pytest.raises(SimulationError, match=r"nail_point must be three finite numbers \[m\], found \(1, 2\)"):
        NailScene(nail_point=(1, 2))  # type: ignore[arg-type]
    with pytest.raises(SimulationError, match=r"above the floor \(z > 0\), found z = -0.1 m"):
        NailScene(nail_point=(0.5, 0.2, -0.1))


def test_scene_from_task() -> None:
    """The task's nail point and scene table set the scene."""
    s = NailScene.from_task({"nail_point": [0.6, 0.2, 1.3], "scene": {"resistance_n_per_m": 2500.0}}, nail=False)
    assert s.nail_point == (0.6, 0.2, 1.3)
    assert s.resistance_n == pytest.approx(NailScene().tip_resistance_n + 2500.0 * 0.035)
    t = NailScene.from_task({"nail_point": [0.6, 0.2, 1.3], "scene": {"tip_resistance_n": 10.0}})
    assert t.resistance_n == pytest.approx(10.0 + NailScene().resistance_n_per_m * 0.035)
    assert not s.nail
