"""Benchmark: read and convert a large OpenHRP VRML model (meshes as IndexedFaceSets, split over Inline files).

Generates a 30-joint chain whose links each Inline a mesh part of ``--vertices`` points (a tessellated
sphere), then times :func:`impactlog.robot.vrml.read_vrml` and :func:`export_urdf` and prints figures.

    .venv/bin/python benchmarks/bench_vrml.py [--vertices 20000] [--links 30]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from impactlog.robot.vrml import export_urdf, read_vrml

PROTOS = """#VRML V2.0 utf8
PROTO Joint [ exposedField SFVec3f translation 0 0 0 exposedField SFRotation rotation 0 0 1 0
  exposedField MFNode children [] exposedField SFString jointType "" exposedField SFInt32 jointId -1
  exposedField SFVec3f jointAxis 0 0 1 exposedField MFFloat llimit [] exposedField MFFloat ulimit [] ]
{ Transform { translation IS translation rotation IS rotation children IS children } }
PROTO Segment [ exposedField SFVec3f centerOfMass 0 0 0 exposedField SFFloat mass 0
  exposedField MFFloat momentsOfInertia [ 0 0 0 0 0 0 0 0 0 ] exposedField MFNode children [ ] ]
{ Group { children IS children } }
PROTO Humanoid [ exposedField SFString name "" exposedField MFNode humanoidBody [ ] ]
{ Transform { children IS humanoidBody } }
"""


def _part(n_vertices: int, seed: int) -> str:
    subdiv = max(1, round(np.log(max(n_vertices - 2, 10) / 10) / np.log(4)))  # 10 * 4**s + 2 vertices
    m = trimesh.creation.icosphere(subdivisions=subdiv, radius=0.05)
    rng = np.random.default_rng(seed)
    pts = m.vertices * (1 + 0.01 * rng.standard_normal((len(m.vertices), 1)))
    idx = np.hstack([m.faces, -np.ones((len(m.faces), 1), dtype=np.int64)])
    points = ",\n".join(" ".join(f"{v:.6f}" for v in p) for p in pts)
    index = "\n".join(" ".join(str(i) for i in row) for row in idx)
    return (
        "#VRML V2.0 utf8\nShape { appearance Appearance { material Material { diffuseColor 0.7 0.7 0.8 } }\n"
        f"geometry IndexedFaceSet {{ coord Coordinate {{ point [\n{points}\n] }}\ncoordIndex [\n{index}\n] }} }}\n"
    )


def generate(root: Path, n_links: int, n_vertices: int) -> tuple[Path, int, int]:
    """Write the model; returns the main file, total vertices and total bytes."""
    (root / "parts").mkdir(parents=True, exist_ok=True)
    total_v = 0
    size = 0
    inner = ""
    for k in reversed(range(n_links)):
        text = _part(n_vertices, k)
        (root / "parts" / f"link{k}.wrl").write_text(text)
        size += len(text)
        total_v += text.count(",\n") + 1
        jtype = "free" if k == 0 else "rotate"
        inner = (
            f'DEF J{k} Joint {{ jointType "{jtype}" jointId {k - 1} jointAxis 0 1 0 translation 0 0 0.1 '
            f"llimit [-1] ulimit [1]\n children [ DEF L{k} Segment {{ mass 1 centerOfMass 0 0 0.05 "
            f'momentsOfInertia [0.01 0 0 0 0.01 0 0 0 0.01] children Inline {{ url "parts/link{k}.wrl" }} }}\n'
            f"{inner} ] }}\n"
        )
    main = PROTOS + f'DEF R Humanoid {{ name "bench" humanoidBody [\n{inner}] }}\n'
    (root / "main.wrl").write_text(main)
    return root / "main.wrl", total_v, size + len(main)


def main() -> None:
    """Generate, read, export; print the figures."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--vertices", type=int, default=20000, help="vertices per link mesh (approximate)")
    p.add_argument("--links", type=int, default=30)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        t0 = time.perf_counter()
        main_file, n_v, size = generate(root / "model", args.links, args.vertices)
        t1 = time.perf_counter()
        model = read_vrml(main_file)
        t2 = time.perf_counter()
        urdf = export_urdf(model, root / "out")
        t3 = time.perf_counter()
        n_f = sum(len(v.faces) for v in model.visuals if v.faces is not None)
        out_bytes = sum(f.stat().st_size for f in (root / "out").rglob("*") if f.is_file())
        print(
            f"model: {args.links} links, {n_v} vertices, {n_f} triangles, {size / 1e6:.1f} MB of VRML in "
            f"{len(model.files)} files (generated in {t1 - t0:.1f} s)"
        )
        rate = f"{size / 1e6 / (t2 - t1):.1f} MB/s, {n_v / (t2 - t1) / 1e6:.2f} M vertices/s"
        print(f"read_vrml:   {t2 - t1:.3f} s  ({rate})")
        print(f"export_urdf: {t3 - t2:.3f} s  ({out_bytes / 1e6:.1f} MB of URDF + OBJ written to {urdf.parent.name}/)")


if __name__ == "__main__":
    main()
