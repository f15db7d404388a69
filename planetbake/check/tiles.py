"""The hex tiles of a bake (``output.tiles``) held to the manifest's ``tiles`` entry.

- tiles.manifest: the entry's level, style, count (10 * 4^level + 2), 12 pentagons
  and files (``formats.tiles_files`` of the bake's formats);
- tiles.json: the layout (``writers/tiles.py``), ids 0..count-1 in order, unit
  centres and corners, as many neighbours as corners;
- tiles.adjacency: the tiling: every tile 5 or 6 corners, exactly 12 pentagons (ids
  0..11); neighbours other tiles, each once; adjacency symmetric, every edge shared
  by exactly two tiles once in each direction, the two tiles holding its corners
  in opposite orders (edge k of tile a, corner k to k + 1, is corner k' + 1 to k' of
  its neighbour b);
- tiles.digest: the topology digest recomputed from the neighbours equals the
  file's and the manifest's;
- tiles.areas: every tile's fan of spherical triangles (centre, corner k, corner
  k + 1) counter-clockwise seen from outside, their areas summing to 4 pi r^2
  within AREA_TOLERANCE (relative; measured about 1e-15 at levels 0 to 7);
- tiles.gltf: tiles.glb's EXT_mesh_features and EXT_structural_metadata against
  the extensions' schema rules (``gltf/extensions``), both chunks' data at
  multiples of 8 bytes, featureCount and the property table's count equal to the
  tile count, every _FEATURE_ID_0 value a tile id, each triangle one tile's, every
  tile drawn, and the table's id, altitude, land and biome columns equal to
  tiles.json's.
"""

from __future__ import annotations

import functools
import hashlib
import struct
from pathlib import Path

import numpy as np

from ..formats import TILE_STYLES, TILES_JSON, TILES_MAX_LEVEL, tiles_files
from ..gltf.accessors import read_accessor
from ..gltf.document import GltfError, GltfFile, load
from ..gltf.extensions import ext_mesh_features as features
from ..gltf.extensions import ext_structural_metadata as metadata
from ..guarded import LIMITS, UnsafeInputError, clip, parse_json, read_bytes
from .manifest import MANIFEST
from .report import CheckRun
from .runner import Emit, run_check

AREA_TOLERANCE = 1e-9
UNIT_TOLERANCE = 1e-7  # tiles.json's unit vectors are rounded to 8 decimals
DIGEST_HEADER = b"planetbake-tiles-1\n"  # geometry/tiles.py writes it; check reads no writer
GLB = "tiles.glb"


class Tiling:
    """tiles.json read into arrays: centres (T, 3), offsets (T + 1,), corners (R, 3),
    neighbours (R,), altitude (T,), land (T,) bool, biome (T,) int or None."""

    def __init__(self, doc: dict) -> None:
        rows = doc["tiles"]
        self.count = len(rows)
        self.ids = np.array([r["id"] for r in rows], np.int64)
        self.centres = np.array([r["centre"] for r in rows], np.float64).reshape(-1, 3)
        degrees = np.array([len(r["corners"]) for r in rows], np.int64)
        self.offsets = np.concatenate([[0], np.cumsum(degrees)]).astype(np.int64)
        self.corners = np.array([c for r in rows for c in r["corners"]], np.float64).reshape(-1, 3)
        self.neighbours = np.array([n for r in rows for n in r["neighbours"]], np.int64)
        self.nbr_counts = np.array([len(r["neighbours"]) for r in rows], np.int64)
        self.altitude = np.array([r["altitude"] for r in rows], np.float64)
        self.land = np.array([r["land"] for r in rows], bool)
        names = doc.get("biomes")
        self.biome = (
            np.array([names.index(r["biome"]) for r in rows], np.int64)
            if isinstance(names, list)
            else None
        )
        self.degrees = degrees
        self.owner = np.repeat(np.arange(self.count, dtype=np.int64), degrees)
        following = np.arange(len(self.neighbours), dtype=np.int64) + 1
        following[self.offsets[1:] - 1] = self.offsets[:-1]
        self.following = following


def check_tiles(root: Path, manifest: dict | None) -> list[CheckRun]:
    """The checks of the tiles the manifest lists (none without a ``tiles`` entry)."""
    if not isinstance(manifest, dict) or manifest.get("tiles") is None:
        return []
    entry = manifest["tiles"]
    runs = [run_check("tiles.manifest", MANIFEST, functools.partial(check_entry, entry, manifest))]
    if any(r.findings for r in runs):
        return runs
    state: dict = {}
    runs.append(
        run_check("tiles.json", TILES_JSON, functools.partial(read_tiles, root, entry, state))
    )
    tiling = state.get("tiling")
    if tiling is None or runs[-1].findings:
        return runs
    runs.append(
        run_check("tiles.adjacency", TILES_JSON, functools.partial(check_adjacency, tiling))
    )
    if runs[-1].findings:
        return runs
    runs.append(
        run_check(
            "tiles.digest", TILES_JSON, functools.partial(check_digest, tiling, state["doc"], entry)
        )
    )
    runs.append(run_check("tiles.areas", TILES_JSON, functools.partial(check_areas, tiling)))
    runs.append(run_check("tiles.gltf", GLB, functools.partial(check_glb, root, tiling)))
    return runs


def check_entry(entry: object, manifest: dict, emit: Emit) -> None:
    """The entry's level, style, count, pentagons and files."""
    if not isinstance(entry, dict):
        emit("/tiles", "is not an object")
        return
    level = entry.get("level")
    if not isinstance(level, int) or not 0 <= level <= TILES_MAX_LEVEL:
        emit("/tiles/level", f"{clip(level)} is not a level 0..{TILES_MAX_LEVEL}")
        return
    if entry.get("style") not in TILE_STYLES:
        emit("/tiles/style", f"{clip(entry.get('style'))} is not one of {list(TILE_STYLES)}")
    if entry.get("count") != 10 * 4**level + 2:
        emit("/tiles/count", f"{clip(entry.get('count'))}, expected 10 * 4^{level} + 2")
    if entry.get("pentagons") != 12:
        emit("/tiles/pentagons", f"{clip(entry.get('pentagons'))}, expected 12")
    target = manifest.get("target")
    formats = target.get("formats") if isinstance(target, dict) else None
    if isinstance(formats, list) and all(isinstance(f, str) for f in formats):
        try:
            want = tiles_files(formats)
        except KeyError:
            want = None
        if want is not None and entry.get("files") != want:
            emit("/tiles/files", f"{clip(entry.get('files'))}, expected {want}")
    radius = entry.get("radius")
    if not isinstance(radius, int | float) or not radius > 0:
        emit("/tiles/radius", f"{clip(radius)} is not a radius")


def read_tiles(root: Path, entry: dict, state: dict, emit: Emit) -> None:
    """tiles.json's layout: the head agrees with the manifest, one tile per id in order,
    unit vectors, a neighbour per corner."""
    try:
        doc = parse_json(read_bytes(root / TILES_JSON, limit=LIMITS["tiles"], root=root))
    except UnsafeInputError as exc:
        emit("", exc.reason)
        return
    except ValueError as exc:
        emit("", f"not JSON: {exc}")
        return
    if not isinstance(doc, dict) or doc.get("format") != "planetbake-tiles":
        emit("/format", "expected 'planetbake-tiles'")
        return
    if doc.get("version") != 1:
        emit("/version", f"{clip(doc.get('version'))}, expected 1")
        return
    for key in ("level", "style", "count", "pentagons", "radius"):
        if doc.get(key) != entry.get(key):
            emit(f"/{key}", f"{clip(doc.get(key))}, the manifest says {clip(entry.get(key))}")
    rows = doc.get("tiles")
    if not isinstance(rows, list) or len(rows) != entry["count"]:
        got = len(rows) if isinstance(rows, list) else clip(rows)
        emit("/tiles", f"{got} tiles, the manifest says {entry['count']}")
        return
    keys = ("id", "centre", "corners", "neighbours", "altitude", "land")
    for i, row in enumerate(rows):
        if not isinstance(row, dict) or any(k not in row for k in keys):
            emit(f"/tiles/{i}", f"expected an object with {', '.join(keys)}")
            return
    try:
        tiling = Tiling(doc)
    except (TypeError, ValueError) as exc:
        emit("/tiles", f"a tile's values are not numbers of the layout's shapes: {exc}")
        return
    wrong = np.flatnonzero(tiling.ids != np.arange(tiling.count))
    if wrong.size:
        emit(f"/tiles/{wrong[0]}/id", f"{tiling.ids[wrong[0]]}, expected {wrong[0]} (ids in order)")
        return
    bad = np.flatnonzero(tiling.nbr_counts != tiling.degrees)
    if bad.size:
        i = int(bad[0])
        emit(
            f"/tiles/{i}/neighbours",
            f"{tiling.nbr_counts[i]} neighbours for {tiling.degrees[i]} corners",
        )
        return
    for name, rows_ in (("centre", tiling.centres), ("corners", tiling.corners)):
        off = np.flatnonzero(np.abs(np.sqrt((rows_ * rows_).sum(axis=1)) - 1.0) > UNIT_TOLERANCE)
        if off.size:
            tile = int(off[0]) if name == "centre" else int(tiling.owner[off[0]])
            emit(f"/tiles/{tile}/{name}", "is not a unit vector")
            return
    if not np.isfinite(tiling.altitude).all():
        emit("/tiles", "an altitude is not a finite number")
        return
    state["tiling"], state["doc"] = tiling, doc


def _pointer(t: Tiling, row: int, what: str = "neighbours") -> str:
    tile = int(t.owner[row])
    return f"/tiles/{tile}/{what}/{int(row - t.offsets[tile])}"


def check_adjacency(t: Tiling, emit: Emit) -> None:
    """5 or 6 corners, 12 pentagons (ids 0..11), neighbours other tiles once each,
    symmetric, every edge once each way with its corners reversed."""
    odd = np.flatnonzero((t.degrees != 5) & (t.degrees != 6))
    if odd.size:
        emit(f"/tiles/{odd[0]}/corners", f"{t.degrees[odd[0]]} corners, expected 5 or 6")
        return
    pentagons = np.flatnonzero(t.degrees == 5)
    if len(pentagons) != 12 or not np.array_equal(pentagons, np.arange(12)):
        emit("/tiles", f"pentagons {pentagons[:16].tolist()}, expected exactly ids 0..11")
    n = t.neighbours
    out = np.flatnonzero((n < 0) | (n >= t.count) | (n == t.owner))
    if out.size:
        emit(_pointer(t, out[0]), f"{n[out[0]]} is not another tile's id")
        return
    fwd = t.owner * t.count + n
    order = np.argsort(fwd, kind="stable")
    twice = np.flatnonzero(fwd[order][1:] == fwd[order][:-1])
    if twice.size:
        row = order[twice[0] + 1]
        emit(_pointer(t, row), f"tile {n[row]} is a neighbour twice")
        return
    rev = n * t.count + t.owner
    found = np.searchsorted(fwd[order], rev)
    found = np.minimum(found, len(fwd) - 1)
    match = fwd[order][found] == rev
    if not match.all():
        row = int(np.flatnonzero(~match)[0])
        emit(
            _pointer(t, row),
            f"tile {t.owner[row]} names {n[row]} as a neighbour, but {n[row]} does not name "
            f"{t.owner[row]}: the adjacency is not symmetric",
        )
        return
    twin = order[found]  # the reverse edge of each edge
    c, nxt = t.corners, t.following
    same = (c[twin] == c[nxt]).all(axis=1) & (c[nxt[twin]] == c).all(axis=1)
    if not same.all():
        row = int(np.flatnonzero(~same)[0])
        emit(
            _pointer(t, row),
            f"the edge from tile {t.owner[row]} to {n[row]} is not the same two corners in "
            "reverse order in both tiles: neighbour k must lie across edge k",
        )


def topology_bytes(offsets: np.ndarray, neighbours: np.ndarray) -> bytes:
    """The digest's canonical bytes (as README states them): header, tile count, then
    per tile its degree and neighbours in edge order, uint32 little-endian."""
    parts = [DIGEST_HEADER, struct.pack("<I", len(offsets) - 1)]
    degrees = np.diff(offsets)
    rows = np.insert(neighbours.astype("<u4"), offsets[:-1], degrees.astype("<u4"))
    parts.append(rows.astype("<u4").tobytes())
    return b"".join(parts)


def check_digest(t: Tiling, doc: dict, entry: dict, emit: Emit) -> None:
    """sha256 of the canonical adjacency bytes equals tiles.json's and the manifest's."""
    digest = hashlib.sha256(topology_bytes(t.offsets, t.neighbours)).hexdigest()
    for where, record in (
        ("/topology/digest", doc),
        ("manifest.json#/tiles/topology/digest", entry),
    ):
        topo = record.get("topology")
        got = topo.get("digest") if isinstance(topo, dict) else None
        if got != digest:
            emit(where, f"{clip(got)}, the neighbours hash to {digest}")


def solid_angles(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Signed solid angles (n,) of spherical triangles of unit vectors (Van Oosterom and
    Strackee 1983): 2 atan2(a . (b x c), 1 + a.b + b.c + c.a); positive counter-clockwise
    seen from outside."""
    triple = (a * np.cross(b, c)).sum(axis=1)
    den = 1.0 + (a * b).sum(axis=1) + (b * c).sum(axis=1) + (c * a).sum(axis=1)
    return 2.0 * np.arctan2(triple, den)


def check_areas(t: Tiling, emit: Emit) -> None:
    """Each fan counter-clockwise seen from outside; the areas sum to 4 pi r^2."""

    def unit(v: np.ndarray) -> np.ndarray:
        return v / np.sqrt((v * v).sum(axis=1))[:, None]

    centres, corners = unit(t.centres), unit(t.corners)
    omega = solid_angles(centres[t.owner], corners, corners[t.following])
    back = np.flatnonzero(omega <= 0)
    if back.size:
        emit(
            _pointer(t, back[0], "corners"),
            "the corners are not counter-clockwise seen from outside around the centre",
        )
        return
    total = float(omega.sum())
    error = abs(total - 4.0 * np.pi) / (4.0 * np.pi)
    if error > AREA_TOLERANCE:
        emit(
            "/tiles",
            f"the tiles' areas sum to {total:.15g} r^2, 4 pi r^2 is {4 * np.pi:.15g} r^2 "
            f"(relative error {error:.2g}, tolerance {AREA_TOLERANCE:g}): they do not "
            "cover the sphere once",
        )


def _chunks_aligned(data: bytes) -> bool:
    if len(data) < 28:
        return False
    (json_len,) = struct.unpack_from("<I", data, 12)
    return (20 + json_len) % 8 == 0 and len(data) % 8 == 0  # both chunks end at multiples of 8


def check_glb(root: Path, t: Tiling, emit: Emit) -> None:
    """tiles.glb's two extensions, their rules, and its ids and properties against
    tiles.json's."""
    try:
        gf = load(root / GLB, GLB, root=root)
    except (GltfError, UnsafeInputError) as exc:
        emit("", str(exc))
        return
    data = read_bytes(root / GLB, limit=LIMITS["gltf"], root=root)
    if not _chunks_aligned(data):
        emit(
            "header",
            "the GLB chunks' data do not start at multiples of 8 bytes (EXT_structural_metadata)",
        )
    doc = gf.doc
    rules = features.problems(doc) + metadata.problems(doc, gf.buffers)
    for pointer, message in rules:
        emit(pointer, message)
    if rules:
        return
    _check_ids(gf, t, emit)


def _check_ids(gf: GltfFile, t: Tiling, emit: Emit) -> None:
    doc = gf.doc
    prims = [
        (m, p, prim)
        for m, mesh in enumerate(doc.get("meshes") or [])
        for p, prim in enumerate(mesh.get("primitives") or [])
    ]
    if len(prims) != 1:
        emit("/meshes", f"{len(prims)} primitives, expected the tiles as one")
        return
    m, p, prim = prims[0]
    here = f"/meshes/{m}/primitives/{p}/extensions/{features.NAME}/featureIds"
    sets = features.feature_ids(prim)
    if len(sets) != 1 or "attribute" not in sets[0] or "propertyTable" not in sets[0]:
        emit(here, "expected one feature ID set read from an attribute, with a property table")
        return
    fid = sets[0]
    if fid["featureCount"] != t.count:
        emit(f"{here}/0/featureCount", f"{fid['featureCount']}, tiles.json has {t.count} tiles")
    try:
        ids = read_accessor(gf, prim["attributes"][features.attribute_name(fid["attribute"])])[:, 0]
        tri = (
            read_accessor(gf, prim["indices"])[:, 0].astype(np.int64).reshape(-1, 3)
            if "indices" in prim
            else np.arange(len(ids)).reshape(-1, 3)
        )
    except (GltfError, KeyError, ValueError) as exc:
        emit(here, f"the feature IDs cannot be read: {exc}")
        return
    whole = ids == np.floor(ids)
    bad = np.flatnonzero(~whole | (ids < 0) | (ids >= t.count))
    if bad.size:
        emit(
            here, f"vertex {bad[0]} has feature ID {ids[bad[0]]!r}, not a tile id 0..{t.count - 1}"
        )
        return
    owner = ids.astype(np.int64)
    mixed = np.flatnonzero(
        (owner[tri[:, 0]] != owner[tri[:, 1]]) | (owner[tri[:, 0]] != owner[tri[:, 2]])
    )
    if mixed.size:
        emit(here, f"triangle {mixed[0]} has vertices of different tiles")
    distinct = np.unique(owner[tri.reshape(-1)])
    if len(distinct) != t.count:
        emit(here, f"{len(distinct)} tiles are drawn, tiles.json has {t.count}")
    tables = metadata.root(doc)["propertyTables"]  # type: ignore[index]
    table = fid["propertyTable"]
    count = tables[table]["count"]
    pointer = f"/extensions/{metadata.NAME}/propertyTables/{table}"
    if count != t.count:
        emit(f"{pointer}/count", f"{count}, tiles.json has {t.count} tiles")
        return
    want: dict[str, np.ndarray] = {
        "id": np.arange(t.count),
        "altitude": t.altitude.astype(np.float32),
        "land": t.land.astype(np.uint8),
    }
    if t.biome is not None:
        want["biome"] = t.biome
    for name, values in want.items():
        try:
            got = metadata.column(doc, gf.buffers, table, name)
        except (ValueError, IndexError, KeyError):
            emit(f"{pointer}/properties", f"no readable {name!r} property")
            continue
        differ = np.flatnonzero(got != values)
        if differ.size:
            i = int(differ[0])
            emit(
                f"{pointer}/properties/{name}",
                f"tile {i}'s {name} is {got[i].item()!r}, tiles.json says {values[i].item()!r} "
                f"({differ.size} tiles differ)",
            )
