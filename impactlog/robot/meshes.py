"""The one mesh resolver: where a URDF's ``<mesh filename>`` is on disk, for every part of impactlog.

The loader (:class:`~impactlog.robot.RobotModel`), the viewer/stream (Rerun's URDF importer is given a
copy of the URDF whose mesh references are the paths resolved here: it resolves nothing itself), the
MuJoCo model (which drops mesh geometry) and the URDF export all go through :class:`MeshResolver`.

A reference is looked up as follows (the first existing file wins):

- ``package://pkg/rest`` (and ``package:///pkg/rest``, an empty host) against, in order,

  1. the model's own package tree: an ancestor folder of the URDF named ``pkg``, or holding a
     ``package.xml`` whose ``<name>`` is ``pkg``, or a ``share/`` ancestor (or any ancestor) whose
     sub-folder ``pkg`` holds a ``package.xml``;
  2. each ``ROS_PACKAGE_PATH`` entry: ``entry/pkg`` or the entry itself when it is package ``pkg``;
  3. each ``AMENT_PREFIX_PATH`` prefix: ``prefix/share/pkg``;
  4. the cmeel share folders: ``<site-packages>/cmeel.prefix/share/pkg`` for every ``sys.path`` entry;
  5. as a relative path ``rest`` against the URDF's folder and its parent (a package tree that is not
     named after its package).

- ``file:///abs/path`` (or ``file://rel``), an absolute path, or a path relative to the URDF's folder.

**Confinement.** A resolved file must lie (lexically, after ``..`` is collapsed) inside the model's
folder or one of its package roots: the URDF's folder, its parent when the folder is named ``urdf``,
``robots``, ``xacro`` or ``models`` (the usual ``<pkg>/urdf/x.urdf`` + ``<pkg>/meshes/`` layout), the
package tree the URDF is in, and every package folder a ``package://`` reference of the URDF resolved
to. ``allow_outside=True`` (``--allow-outside-paths``) lifts this. A refused file is named in the
warning; it is never opened. Symbolic links inside an allowed folder are followed.
"""

from __future__ import annotations

import copy
import os
import re
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from urllib.parse import unquote

from impactlog.errors import ModelError, check_not_lfs_pointer

MODEL_FOLDER_NAMES = ("urdf", "robots", "xacro", "models")
"""A URDF in a folder of one of these names has its model folder one level up."""

GEOMETRY_KINDS = ("mesh", "box", "cylinder", "sphere", "capsule")


class MeshWarning(UserWarning):
    """A visual of a robot model that cannot be resolved, is refused by confinement or cannot be read."""


@dataclass(frozen=True)
class MeshLookup:
    """Where a mesh reference was looked for.

    Attributes:
        reference: the URDF's ``filename`` text.
        path: the file found (absolute), or None.
        searched: every candidate path tried, in order.
        refused: candidates that exist but lie outside the model's folder and package roots.
        root: the allowed folder ``path`` lies in (None when not found).
    """

    reference: str
    path: Path | None
    searched: tuple[Path, ...]
    refused: tuple[Path, ...]
    root: Path | None = None

    def why(self) -> str:
        """Why the reference has no file: refused, or not found (naming the places searched)."""
        if self.refused:
            return (
                f"refused: {', '.join(map(str, self.refused))} lies outside the model's folder and its package "
                "roots (--allow-outside-paths allows it)"
            )
        return "not found; searched: " + (", ".join(map(str, self.searched)) or "nothing (empty reference)")


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` (or ``<collision>``) geometry of a URDF link.

    Attributes:
        link: the link name.
        index: its position among the link's visuals (Rerun's ``visual_<index>``).
        kind: ``mesh``, ``box``, ``cylinder``, ``sphere``, ``capsule`` or ``?`` (no known geometry).
        reference: the mesh ``filename`` (None for primitives).
        path: the resolved mesh file (None for primitives and unresolved meshes).
        problem: why the visual cannot be drawn (None when it can).
    """

    link: str
    index: int
    kind: str
    reference: str | None
    path: Path | None
    problem: str | None


def _norm(p: Path) -> Path:
    return Path(os.path.normpath(os.path.abspath(p)))


def _inside(p: Path, root: Path) -> bool:
    return p == root or root in p.parents


def _package_name(folder: Path) -> str | None:
    """The ``<name>`` of ``folder/package.xml``, None without one (or unreadable)."""
    f = folder / "package.xml"
    if not f.is_file():
        return None
    try:
        name = ET.parse(f).getroot().findtext("name")
    except (ET.ParseError, OSError):
        return None
    return name.strip() if name else None


def model_folders(model_file: Path, package_names: set[str] | frozenset[str] = frozenset()) -> tuple[Path, ...]:
    """The folders a model file's own references (meshes, VRML Inlines and EXTERNPROTOs) may lie in:
    the file's folder, its parent for a ``urdf/``-like folder (:data:`MODEL_FOLDER_NAMES`), and the
    package tree the file is in (the nearest ancestor holding a ``package.xml`` or named after one of
    ``package_names``)."""
    model_file = _norm(model_file)
    here = model_file.parent
    out = [here]
    if here.name in MODEL_FOLDER_NAMES:
        out.append(here.parent)
    for anc in model_file.parents:
        if anc.name in package_names or (anc / "package.xml").is_file():
            out.append(anc)
            break
    return tuple(dict.fromkeys(out))


def inside_any(path: Path, roots: tuple[Path, ...]) -> Path | None:
    """The first of ``roots`` that ``path`` lies in (lexically, after ``..`` is collapsed), or None."""
    p = _norm(path)
    return next((r for r in roots if _inside(p, _norm(r))), None)


def split_package(reference: str) -> tuple[str, str] | None:
    """(package, rest) of a ``package://`` or ``package:///`` reference, None for anything else."""
    if not reference.startswith("package://"):
        return None
    body = reference[len("package://") :].lstrip("/")
    pkg, _, rest = body.partition("/")
    return pkg, rest


class MeshResolver:
    """Resolves the mesh references of one URDF (see the module docstring for the rules).

    Args:
        urdf_path: the URDF file.
        references: every mesh reference of the URDF (their package names widen the model's package tree).
        allow_outside: resolve files outside the model's folder and package roots too.
    """

    def __init__(self, urdf_path: str | Path, references: tuple[str, ...] = (), *, allow_outside: bool = False):
        self.urdf_path = _norm(Path(urdf_path))
        self.allow_outside = allow_outside
        self._references = references

    # --- where to look ------------------------------------------------------------------------------
    def package_candidates(self, pkg: str) -> list[Path]:
        """Folders that may be package ``pkg``, in search order (existing or not)."""
        out: list[Path] = []
        for anc in self.urdf_path.parents:
            if anc.name == pkg or _package_name(anc) == pkg:
                out.append(anc)
            sub = anc / pkg
            if (anc.name == "share" and sub.is_dir()) or _package_name(sub) == pkg:
                out.append(sub)
        for entry in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
            e = Path(entry)
            out.append(e if (e.name == pkg or _package_name(e) == pkg) else e / pkg)
        for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
            out.append(Path(prefix) / "share" / pkg)
        for site in sys.path:
            if site and (Path(site) / "cmeel.prefix").is_dir():
                out.append(Path(site) / "cmeel.prefix" / "share" / pkg)
        return list(dict.fromkeys(map(_norm, out)))

    @cached_property
    def model_folders(self) -> tuple[Path, ...]:
        """The model's folder(s) (see :func:`model_folders`), widened by the packages the URDF names."""
        pkgs = {p for r in self._references if (s := split_package(r)) is not None for p in (s[0],)}
        return model_folders(self.urdf_path, pkgs)

    @cached_property
    def package_roots(self) -> tuple[Path, ...]:
        """Every folder a ``package://`` reference of the URDF resolves to (the package roots)."""
        out: list[Path] = []
        for r in self._references:
            s = split_package(r)
            if s is None:
                continue
            for root in self.package_candidates(s[0]):
                if _norm(root / s[1]).is_file():
                    out.append(root)
                    break
        return tuple(dict.fromkeys(out))

    @property
    def allowed_roots(self) -> tuple[Path, ...]:
        """The folders a resolved file must lie in (unless ``allow_outside``)."""
        return tuple(dict.fromkeys((*self.model_folders, *self.package_roots)))

    # --- lookup --------------------------------------------------------------------------------------
    def lookup(self, reference: str) -> MeshLookup:
        """Find ``reference`` (never raises; see :class:`MeshLookup`)."""
        here = self.urdf_path.parent
        cands: list[tuple[Path, Path | None]] = []  # (candidate, the package root it was found through)
        s = split_package(reference)
        if s is not None:
            pkg, rest = s
            cands += [(root / rest, root) for root in self.package_candidates(pkg)]
            cands += [(here / rest, None), (here.parent / rest, None)]
        elif reference.startswith("file://"):
            p = Path(unquote(reference[len("file://") :]))
            cands.append((p if p.is_absolute() else here / p, None))
        elif reference:
            p = Path(reference)
            cands.append((p if p.is_absolute() else here / p, None))
        searched: list[Path] = []
        refused: list[Path] = []
        allowed = self.allowed_roots
        for cand, via in cands:
            c = _norm(cand)
            if c in searched:
                continue
            searched.append(c)
            roots = allowed if via is None else (*allowed, via)
            root = next((r for r in roots if _inside(c, r)), None)
            if root is None and not self.allow_outside:
                if c.is_file():
                    refused.append(c)
                continue
            if c.is_file():
                return MeshLookup(reference, c, tuple(searched), tuple(refused), root)
        return MeshLookup(reference, None, tuple(searched), tuple(refused))


def mesh_problem(path: Path) -> str | None:
    """Why the mesh file ``path`` cannot be read as a mesh (a cheap check of its header), or None.

    STL (binary: 84-byte header and 50 bytes per triangle; or ASCII ``solid``), OBJ, COLLADA ``.dae``,
    glTF/GLB and PLY are recognised by their first bytes; other extensions are refused.

    Raises:
        ModelError: the file is a Git LFS pointer (the repository's large files were never pulled: every
            mesh is missing, not one).
    """
    try:
        size = path.stat().st_size
        with path.open("rb") as f:
            head = f.read(512)
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    check_not_lfs_pointer(path, head, ModelError)
    if size == 0:
        return "is empty"
    ext = path.suffix.lower()
    if ext == ".stl":
        if head[:5].lower() == b"solid" and b"facet" in _peek(path, 4096):
            return None
        if size >= 84 and 84 + 50 * int.from_bytes(head[80:84], "little") == size:
            return None
        return f"is not an STL file ({size} bytes, neither ASCII 'solid ... facet' nor binary 84 + 50 n bytes)"
    if ext == ".obj":
        return None if re.search(rb"^\s*v\s", _peek(path, 65536), re.M) else "is not an OBJ file (no 'v' vertex line)"
    if ext == ".dae":
        return None if b"<COLLADA" in _peek(path, 4096) else "is not a COLLADA file (no <COLLADA element)"
    if ext == ".glb":
        return None if head[:4] == b"glTF" else "is not a GLB file (no glTF magic)"
    if ext == ".gltf":
        return None if head.lstrip()[:1] == b"{" else "is not a glTF file (not JSON)"
    if ext == ".ply":
        return None if head[:3] == b"ply" else "is not a PLY file (no 'ply' magic)"
    return f"has an extension no mesh reader knows ({ext or 'none'}; expected .stl .obj .dae .glb .gltf .ply)"


def _peek(path: Path, n: int) -> bytes:
    with path.open("rb") as f:
        return f.read(n)


def link_geometries(root: ET.Element, tag: str = "visual") -> list[tuple[str, int, ET.Element, ET.Element | None]]:
    """(link, index, the ``<visual>``/``<collision>`` element, its geometry child or None) of every link."""
    out = []
    for link in root.findall("link"):
        for k, el in enumerate(link.findall(tag)):
            g = el.find("geometry")
            shape = next((c for c in g if c.tag in GEOMETRY_KINDS), None) if g is not None else None
            out.append((link.get("name", ""), k, el, shape))
    return out


def resolve_visuals(resolver: MeshResolver, root: ET.Element, tag: str = "visual") -> tuple[Visual, ...]:
    """Every ``<visual>`` (``tag="collision"``: collision geometry) of the URDF, its mesh resolved and checked."""
    out = []
    for link, k, _el, shape in link_geometries(root, tag):
        if shape is None:
            out.append(Visual(link, k, "?", None, None, "has no box, cylinder, sphere, capsule or mesh geometry"))
            continue
        if shape.tag != "mesh":
            out.append(Visual(link, k, shape.tag, None, None, None))
            continue
        ref = shape.get("filename", "")
        found = resolver.lookup(ref)
        problem = found.why() if found.path is None else mesh_problem(found.path)
        out.append(Visual(link, k, "mesh", ref, found.path, problem))
    return tuple(out)


def resolved_urdf_text(root: ET.Element, visuals: tuple[Visual, ...], collisions: tuple[Visual, ...]) -> str:
    """The URDF with every mesh reference replaced by its resolved absolute path and the geometry that
    cannot be drawn removed (what the viewer's importer and yourdfpy read)."""
    tree = copy.deepcopy(root)
    for tag, items in (("visual", visuals), ("collision", collisions)):
        by_key = {(v.link, v.index): v for v in items}
        for link, k, el, shape in link_geometries(tree, tag):
            v = by_key[(link, k)]
            if v.problem is not None:
                parent = next(p for p in tree.findall("link") if p.get("name") == link)
                parent.remove(el)
            elif shape is not None and shape.tag == "mesh" and v.path is not None:
                shape.set("filename", str(v.path))
    return ET.tostring(tree, encoding="unicode")
