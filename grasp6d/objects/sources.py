"""Where objects come from: procedural shapes, a Princeton Shape Benchmark folder, URDF object
folders (pybullet's `random_urdfs`), any folder of meshes, or one mesh file.

`discover(src)` lists lightweight `ObjectRef`s (nothing is loaded); workers call `ref.load()`.
Source strings: ``procedural:N[:SEED]``, ``fixtures``, a mesh file, or a folder; several joined
by ``+`` are their objects one source after the other (``procedural:500:1+objects/random_urdfs``).

Locations: a procedural object is ``seed:index``; a fixture object is ``fixtures:<path>``, relative
to the package's fixtures, so that it loads wherever the package is installed; any other object is
the path of its file as discovered. What a dataset records is `ObjectRef.portable_location`:
never a path of the machine that made it.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from pathlib import Path

from .._internal.shipped import FIXTURES, OBJECTS_DIR
from .mesh import MESH_SUFFIXES, Object

# The procedural module is imported where procedural objects are named or built: it imports
# trimesh and manifold3d (about two seconds), which mesh files and fixtures do not need.

#: The paper's scale for Princeton Shape Benchmark models (comparable in size with the hand).
PSB_SCALE = 0.3
#: Prefix of a location inside the package's fixtures: ``fixtures:objects/bottle.ply``.
FIXTURES_PREFIX = "fixtures:"
#: Joins several sources into one (their objects in that order).
SOURCE_SEPARATOR = "+"


def source_parts(src: str | Path) -> list[str]:
    """The single sources of a source string (itself, unless it joins several with ``+`` and is
    not itself an existing path)."""
    s = str(src)
    if SOURCE_SEPARATOR not in s or Path(s).exists():
        return [s]
    parts = s.split(SOURCE_SEPARATOR)
    if not all(parts):
        raise ValueError(f"empty source in {s!r}")
    return parts


def resolve_location(location: str) -> Path:
    """The file a mesh or URDF location names (``fixtures:`` locations inside the installed package)."""
    if location.startswith(FIXTURES_PREFIX):
        return FIXTURES / location[len(FIXTURES_PREFIX) :]
    return Path(location)


@dataclass(frozen=True)
class ObjectRef:
    """A reference to one object: enough to load it anywhere, deterministically."""

    name: str
    kind: str  #: "procedural", "mesh" or "urdf"
    location: str  #: "seed:index" for procedural objects, "fixtures:<path>" for fixtures, else a file path
    scale: float = 1.0
    category: str = ""  #: class label where the source has one (PSB .cla files)

    def load(self) -> Object:
        """Builds the object (ValueError or OSError for a broken mesh)."""
        if self.kind == "procedural":
            from .procedural import make_object  # cost: see the module's imports

            seed, index = (int(x) for x in self.location.split(":"))
            obj = make_object(seed, index)
            if self.scale != 1.0:
                obj = Object.from_arrays(obj.vertices, obj.faces, scale=self.scale)
        elif self.kind == "mesh":
            obj = Object.load(resolve_location(self.location), scale=self.scale)
        elif self.kind == "urdf":
            mesh, scale = urdf_mesh(resolve_location(self.location))
            obj = Object.load(mesh, scale=self.scale * scale)
        else:
            raise ValueError(f"unknown object kind {self.kind!r}")
        obj.name = self.name
        return obj

    def to_dict(self) -> dict:
        """The reference as a JSON-ready dict (a dataset's manifest records it)."""
        return asdict(self)

    def portable_location(self, source: str | Path) -> str:
        """The location as a dataset records it, with no path of this machine: procedural
        (``seed:index``) and fixture (``fixtures:<path>``) locations as they are; a file found in
        a folder `source` relative to that folder (the dataset's config names the source); the
        file of a single-file source by its name."""
        if self.kind == "procedural" or self.location.startswith(FIXTURES_PREFIX):
            return self.location
        path = Path(self.location)
        for part in source_parts(source):
            try:
                rel = path.relative_to(Path(part))
            except ValueError:
                continue
            return rel.as_posix() if rel.parts else path.name
        return path.name


def urdf_mesh(urdf: Path) -> tuple[Path, float]:
    """The mesh file (visual, else collision) of a single-link URDF object and its uniform scale."""
    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as e:
        raise ValueError(f"{urdf}: not a valid URDF: {e}") from e
    for tag in ("visual", "collision"):
        for element in root.iter(tag):
            m = element.find("geometry/mesh")
            if m is None:
                continue
            s = [float(x) for x in m.get("scale", "1 1 1").split()]
            if len(set(s)) != 1:
                raise ValueError(f"{urdf}: non-uniform mesh scale {s} is not supported")
            return mesh_file(urdf, m.get("filename", "")), s[0]
    raise ValueError(f"{urdf}: no <mesh> in a visual or collision element")


def mesh_file(urdf: Path, filename: str) -> Path:
    """Where a URDF's mesh `filename` lies: relative to the URDF, a ``file://`` path, or
    ``package://NAME/rest`` under the nearest folder above the URDF called NAME (ROS's layout)."""
    if filename.startswith("file://"):
        return Path(filename[len("file://") :]).resolve()
    if filename.startswith("package://"):
        name, _, rest = filename[len("package://") :].partition("/")
        for folder in urdf.resolve().parents:
            if folder.name == name:
                return (folder / rest).resolve()
        raise ValueError(
            f"{urdf}: mesh {filename!r} names package {name!r}, but no folder above the URDF is called that"
        )
    return (urdf.parent / filename).resolve()


def read_cla(path: Path) -> dict[str, str]:
    """Model id -> class name from a Princeton Shape Benchmark .cla classification file."""
    out: dict[str, str] = {}
    lines = [ln.split() for ln in path.read_text().splitlines() if ln.strip()]
    i = 2  # "PSB 1", then "<classes> <models>"
    while i < len(lines):
        name, _parent, count = lines[i][0], lines[i][1], int(lines[i][2])
        for ln in lines[i + 1 : i + 1 + count]:
            out[ln[0]] = name
        i += 1 + count
    return out


def _psb(folder: Path, scale: float) -> list[ObjectRef]:
    classes: dict[str, str] = {}
    for cla in sorted(folder.rglob("*.cla")):
        classes.update(read_cla(cla))
    refs = []
    for off in sorted(folder.glob("db/*/m*/m*.off"), key=lambda p: int(re.sub(r"\D", "", p.stem) or 0)):
        mid = re.sub(r"\D", "", off.stem)
        refs.append(ObjectRef(off.stem, "mesh", str(off), scale, classes.get(mid, "")))
    return refs


def portable_source(src: str | Path) -> str:
    """A source string with no path of this machine: each folder or file by its name only."""
    named = [p if p.startswith("procedural:") or p == "fixtures" else Path(p).name for p in source_parts(src)]
    return SOURCE_SEPARATOR.join(named)


def discover(src: str | Path, scale: float | None = None) -> list[ObjectRef]:
    """The objects of a source, in a deterministic order. `scale` defaults to 0.3 for a Princeton
    Shape Benchmark folder (the paper's) and 1 otherwise."""
    return [ref for _, refs in discover_parts(src, scale) for ref in refs]


def discover_parts(src: str | Path, scale: float | None = None) -> list[tuple[str, list[ObjectRef]]]:
    """Each single source of `src` with its objects, in order (see `discover`)."""
    return [(part, _discover_one(part, scale)) for part in source_parts(src)]


def _discover_one(s: str, scale: float | None) -> list[ObjectRef]:
    """The objects of one single source."""
    if s.startswith("procedural:"):
        parts = s.split(":")
        if len(parts) not in (2, 3) or not all(p.isdigit() for p in parts[1:]):
            raise ValueError(f"procedural source must be 'procedural:N' or 'procedural:N:SEED', got {s!r}")
        n, seed = int(parts[1]), int(parts[2]) if len(parts) == 3 else 0
        from .procedural import KINDS  # cost: see the module's imports

        return [
            ObjectRef(f"{KINDS[i % len(KINDS)]}-{i:05d}", "procedural", f"{seed}:{i}", scale or 1.0) for i in range(n)
        ]
    if s == "fixtures":
        return [
            ObjectRef(p.stem, "mesh", FIXTURES_PREFIX + p.relative_to(FIXTURES).as_posix(), scale or 1.0)
            for p in fixture_object_paths()
        ]
    path = Path(s)
    if path.is_file():
        if path.suffix.lower() == ".urdf":
            return [ObjectRef(path.stem, "urdf", str(path), scale or 1.0)]
        return [ObjectRef(path.stem, "mesh", str(path), scale or 1.0)]
    if not path.is_dir():
        raise FileNotFoundError(f"object source not found: {s}")
    if any(path.glob("db/*/m*/m*.off")):
        return _psb(path, PSB_SCALE if scale is None else scale)
    urdfs = sorted(path.rglob("*.urdf"))
    if urdfs:
        return [ObjectRef(u.stem, "urdf", str(u), scale or 1.0) for u in urdfs]
    meshes = sorted(p for p in path.rglob("*") if p.suffix.lower() in MESH_SUFFIXES)
    if not meshes:
        raise ValueError(f"{s}: no meshes ({', '.join(MESH_SUFFIXES)}) or URDF objects found")
    names = [str(p.relative_to(path).with_suffix("")).replace("/", "_") for p in meshes]
    return [ObjectRef(n, "mesh", str(p), scale or 1.0) for n, p in zip(names, meshes, strict=True)]


def load_objects(refs: list[ObjectRef]) -> tuple[list[Object], dict[str, str]]:
    """Every object of `refs` that loads, and the reason of each that does not (by name): one broken
    mesh of a folder leaves that object out, not the folder. ValueError when none loads."""
    objects, skipped = [], {}
    for ref in refs:
        try:
            objects.append(ref.load())
        except (ValueError, OSError) as e:
            skipped[ref.name] = str(e)
    if refs and not objects:
        raise ValueError(f"none of the {len(refs)} objects loads; the first: {next(iter(skipped.values()))}")
    return objects, skipped


def fixture_object_paths() -> list[Path]:
    """The fixture meshes shipped with the package, sorted by name."""
    return sorted(p for p in OBJECTS_DIR.iterdir() if p.suffix.lower() in MESH_SUFFIXES)


def fixture_object(name: str) -> Object:
    """A fixture object by file stem (e.g. "bottle")."""
    paths = {p.stem: p for p in fixture_object_paths()}
    if name not in paths:
        raise ValueError(f"no fixture object {name!r}; available: {sorted(paths)}")
    return Object.load(paths[name])


def portable_text(text: str, source: str) -> str:
    """`text` (an error message) with the paths of the object source's folder and of the package's
    fixtures taken out: the files it names relative to them, as a shard's `location` names them."""
    roots = {str(FIXTURES.resolve()): FIXTURES_PREFIX, str(FIXTURES): FIXTURES_PREFIX}
    for part in source_parts(source):
        if not part.startswith("procedural:") and part != "fixtures":
            src = Path(part)
            folder = src if src.is_dir() else src.parent
            roots |= {str(folder.resolve()): "", str(folder): ""}
    for root in sorted(roots, key=len, reverse=True):  # the longest first: a folder inside another
        if root not in ("", "."):
            text = text.replace(root + os.sep, roots[root])
    return text
