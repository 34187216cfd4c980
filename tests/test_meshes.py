"""The one mesh resolver (issue 15 item 1, issue 16 item 8): package trees, ROS/ament/cmeel search
folders, the viewer drawing exactly the visuals the loader found, warnings, --strict, confinement."""

from __future__ import annotations

import hashlib
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

from impactlog import names
from impactlog.errors import ModelError
from impactlog.robot import RobotModel
from impactlog.robot.meshes import MeshResolver, MeshWarning
from impactlog.store import Signal, Trial

LINKS = ("base", "thigh", "shin", "foot")


def _stl(path: Path, extents: tuple[float, float, float]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(trimesh.creation.box(extents=extents).export(file_type="stl"))
    return path


def _urdf(visuals: dict[str, list[str]]) -> str:
    """A 3-joint chain; ``visuals`` link -> mesh references (one <visual> each)."""
    out = ['<?xml version="1.0"?>', '<robot name="pkgbot">']
    for link in LINKS:
        vis = "".join(
            f'<visual><geometry><mesh filename="{ref}"/></geometry></visual>' for ref in visuals.get(link, [])
        )
        out.append(
            f'<link name="{link}"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" '
            f'iyz="0" izz="0.01"/></inertial>{vis}</link>'
        )
    for k, (parent, child) in enumerate(zip(LINKS[:-1], LINKS[1:], strict=True)):
        out.append(
            f'<joint name="j{k}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            '<origin xyz="0 0 -0.2"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="5"/></joint>'
        )
    for sole, y in (("rsole", -0.05), ("lsole", 0.05)):  # sole frames (soles from geometry: test_soles.py)
        out.append(
            f'<link name="{sole}"/><joint name="{sole}_fix" type="fixed"><parent link="foot"/>'
            f'<child link="{sole}"/><origin xyz="0 {y} -0.015"/></joint>'
        )
    out.append("</robot>")
    return "\n".join(out)


@pytest.fixture
def package_tree(tmp_path: Path) -> Path:
    """ws/src/pkgbot_description/{package.xml, urdf/pkgbot.urdf, meshes/<sub>/...}: package://, package:///,
    relative and file:// references."""
    pkg = tmp_path / "ws" / "src" / "pkgbot_description"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "package.xml").write_text("<package><name>pkgbot_description</name></package>")
    _stl(pkg / "meshes" / "visual" / "base.stl", (0.3, 0.2, 0.1))
    _stl(pkg / "meshes" / "visual" / "thigh.stl", (0.05, 0.05, 0.2))
    _stl(pkg / "meshes" / "parts" / "shin.stl", (0.04, 0.04, 0.2))
    _stl(pkg / "meshes" / "parts" / "foot.stl", (0.2, 0.1, 0.03))
    _stl(pkg / "meshes" / "parts" / "toe.stl", (0.05, 0.1, 0.02))
    urdf = pkg / "urdf" / "pkgbot.urdf"
    urdf.write_text(
        _urdf(
            {
                "base": ["package://pkgbot_description/meshes/visual/base.stl"],
                "thigh": ["package:///pkgbot_description/meshes/visual/thigh.stl"],
                "shin": ["../meshes/parts/shin.stl"],
                "foot": [
                    f"file://{pkg / 'meshes' / 'parts' / 'foot.stl'}",
                    "package://pkgbot_description/meshes/parts/toe.stl",
                ],
            }
        )
    )
    return urdf


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _rrd_visuals(rrd: Path) -> dict[str, list[str]]:
    """visual entity -> sha256 of each Asset3D blob logged on it (read back with Rerun's reader)."""
    from rerun.chunk import RrdReader

    out: dict[str, list[str]] = {}
    for chunk in RrdReader(rrd).stream():
        parts = chunk.entity_path.split("/")
        if "visual_geometries" not in parts:
            continue
        rb = chunk.to_record_batch()
        if "Asset3D:blob" in rb.schema.names:
            for blob in rb.column("Asset3D:blob").to_pylist():
                data = bytes(np.asarray(blob[0] if isinstance(blob[0], list) else blob, dtype=np.uint8))
                out.setdefault(chunk.entity_path, []).append(hashlib.sha256(data).hexdigest())
    return out


def _trial(robot: RobotModel, tmp_path: Path) -> Path:
    t = np.arange(50) * 10_000_000
    q = np.column_stack([0.3 * np.sin(np.arange(50) / 10 + k) for k in range(robot.nj)])
    base = np.tile([0.0, 0.0, 0.8, 0.0, 0.0, 0.0, 1.0], (50, 1))
    sigs = [
        Signal.canonical(names.Q, t, q, robot.joint_names),
        Signal.canonical(names.BASE, t, base, names.POSE_COLUMNS),
    ]
    trial = Trial({s.name: s for s in sigs}, robot=robot.name, sources=["test"])
    return trial.save(tmp_path / "trial")


def test_package_tree_every_visual_in_the_rrd(package_tree: Path, tmp_path: Path, monkeypatch) -> None:
    """package://, package:///, relative and file:// meshes under <pkg>/meshes/<sub>/: the loader resolves
    all five, and `view --save x.rrd` holds exactly those five files' bytes, whatever ROS_PACKAGE_PATH says."""
    from impactlog.cli import main

    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "elsewhere"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeshWarning)
        robot = RobotModel(package_tree)
    found = [v for v in robot.visuals if v.path is not None]
    assert len(found) == 5 and all(v.problem is None for v in robot.visuals)
    pkg = package_tree.parent.parent
    assert {v.path for v in found} == {p for p in (pkg / "meshes").rglob("*.stl")}
    out = tmp_path / "x.rrd"
    assert main(["view", str(_trial(robot, tmp_path)), "--robot", str(package_tree), "--save", str(out)]) == 0
    drawn = _rrd_visuals(out)
    measured = {p: h for p, h in drawn.items() if p.startswith("/measured/")}
    assert sorted(h for hs in measured.values() for h in hs) == sorted(_sha(v.path) for v in found)
    per_link = {link: sum(1 for p in measured if f"/{link}/" in p) for link in LINKS}
    assert per_link == {"base": 1, "thigh": 1, "shin": 1, "foot": 2}


def test_talos_like_share_layout_and_search_paths(tmp_path: Path, monkeypatch) -> None:
    """example-robot-data's layout (share/<pkg>/robots/<x>_data/robots/x.urdf, package://<pkg>/robots/...),
    and packages found through ROS_PACKAGE_PATH, AMENT_PREFIX_PATH and a cmeel prefix on sys.path."""
    share = tmp_path / "site" / "cmeel.prefix" / "share"
    data = share / "example-robot-data" / "robots" / "mini_data"
    mesh = _stl(data / "meshes" / "v1" / "base.stl", (0.1, 0.1, 0.1))
    urdf = data / "robots" / "mini.urdf"
    urdf.parent.mkdir(parents=True)
    urdf.write_text(_urdf({"base": ["package://example-robot-data/robots/mini_data/meshes/v1/base.stl"]}))
    assert RobotModel(urdf).visuals[0].path == mesh

    outside = tmp_path / "gen" / "robot.urdf"  # a generated URDF far from its packages
    outside.parent.mkdir()
    outside.write_text(_urdf({"base": ["package://ros_pkg/m.stl"], "thigh": ["package://ament_pkg/m.stl"]}))
    ros = _stl(tmp_path / "ros" / "ros_pkg" / "m.stl", (0.1, 0.1, 0.1))
    ament = _stl(tmp_path / "ament" / "share" / "ament_pkg" / "m.stl", (0.1, 0.1, 0.1))
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ros"))
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "ament"))
    res = MeshResolver(outside, ("package://ros_pkg/m.stl", "package://ament_pkg/m.stl"))
    assert res.lookup("package://ros_pkg/m.stl").path == ros
    assert res.lookup("package://ament_pkg/m.stl").path == ament
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    cmeel = MeshResolver(outside, ())
    assert cmeel.lookup("package://example-robot-data/robots/mini_data/meshes/v1/base.stl").path == mesh


def test_unresolved_visual_warns_naming_places_and_strict_refuses(package_tree: Path) -> None:
    """A missing mesh and an unreadable one are warnings naming the visual and where it was searched
    (the other visuals still drawn); --strict makes the first an error."""
    (package_tree.parent.parent / "meshes" / "parts" / "shin.stl").write_bytes(b"not an stl at all")
    text = package_tree.read_text().replace("visual/thigh.stl", "visual/gone.stl")
    package_tree.write_text(text)
    with pytest.warns(MeshWarning) as got:
        robot = RobotModel(package_tree)
    msgs = [str(w.message) for w in got]
    assert any(
        "visual 0 of link 'thigh' (package:///pkgbot_description/meshes/visual/gone.stl) not found; searched: " in m
        and str(package_tree.parent.parent / "meshes" / "visual" / "gone.stl") in m
        for m in msgs
    ), msgs
    assert any("link 'shin'" in m and "is not an STL file" in m for m in msgs), msgs
    assert sum(v.problem is None for v in robot.visuals) == 3
    assert "gone.stl" not in robot.resolved_urdf_path.read_text()  # never handed to the viewer
    with pytest.raises(
        ModelError, match=r"visual 0 of link 'thigh' .* not found; searched: .*\(and 1 more\) \[--strict\]"
    ):
        RobotModel(package_tree, strict=True)


def test_cli_strict_flag(package_tree: Path, tmp_path: Path, capsys) -> None:
    """`impactlog robot X --strict` exits 1 with the one-line error; without it, a note and exit 0."""
    from impactlog.cli import main

    package_tree.write_text(package_tree.read_text().replace("visual/base.stl", "visual/none.stl"))
    assert main(["robot", str(package_tree)]) == 0
    assert "note: robot pkgbot: visual 0 of link 'base'" in capsys.readouterr().err
    assert main(["robot", str(package_tree), "--strict"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("impactlog: error: robot pkgbot: visual 0 of link 'base'") and "[--strict]" in err


# ---------------------------------------------------------------- confinement (issue 16 item 8)
@pytest.fixture
def hostile(tmp_path: Path) -> tuple[Path, Path]:
    """A model whose meshes point out of its folder: ../../.., file:// and package://pkg/../../.."""
    secret = _stl(tmp_path / "secret" / "shadow.stl", (0.1, 0.1, 0.1))
    pkg = tmp_path / "ws" / "bot"
    (pkg / "urdf").mkdir(parents=True)
    _stl(pkg / "meshes" / "ok.stl", (0.1, 0.1, 0.1))
    depth = "../" * 3
    urdf = pkg / "urdf" / "bot.urdf"
    urdf.write_text(
        _urdf(
            {
                "base": ["package://bot/meshes/ok.stl"],
                "thigh": [f"{depth}secret/shadow.stl"],
                "shin": [f"file://{secret}"],
                "foot": ["package://bot/../../secret/shadow.stl"],
            }
        )
    )
    return urdf, secret


def test_paths_outside_the_model_refused_and_named(hostile: tuple[Path, Path]) -> None:
    """Each escaping reference is refused, named in a warning with the file it would have opened; the
    viewer's copy of the URDF holds none of them; resolve_mesh (the export's) refuses too."""
    urdf, secret = hostile
    with pytest.warns(MeshWarning) as got:
        robot = RobotModel(urdf)
    refused = [str(w.message) for w in got if "refused" in str(w.message)]
    assert len(refused) == 3, refused
    for link in ("thigh", "shin", "foot"):
        assert any(f"link '{link}'" in m and f"refused: {secret} lies outside the model's folder" in m for m in refused)
    assert all("--allow-outside-paths allows it" in m for m in refused)
    assert [v.link for v in robot.visuals if v.path is not None] == ["base"]
    assert str(secret) not in robot.resolved_urdf_path.read_text()
    with pytest.raises(ModelError, match="refused: .*shadow.stl lies outside"):
        robot.resolve_mesh(f"file://{secret}")


def test_allow_outside_paths(hostile: tuple[Path, Path], tmp_path: Path, capsys) -> None:
    """With allow_outside_paths (--allow-outside-paths) the same references resolve to the outside file,
    without a warning; on the command line, without the flag a note names it, with it none."""
    from impactlog.cli import main

    urdf, secret = hostile
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeshWarning)
        robot = RobotModel(urdf, allow_outside_paths=True)
    assert [v.path for v in robot.visuals] == [urdf.parent.parent / "meshes" / "ok.stl", secret, secret, secret]
    assert main(["robot", str(urdf)]) == 0
    assert capsys.readouterr().err.count(f"refused: {secret}") == 3
    assert main(["robot", str(urdf), "--allow-outside-paths"]) == 0
    assert "refused" not in capsys.readouterr().err
