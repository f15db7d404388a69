"""Checks of one glTF file (.glb or .gltf): structure, data, and the geometry in it.

Structure: the GLB container, the compact JSON schema (schema.py) and its
index references, declared extensions, buffer sizes and 4-byte alignment,
accessor data (exact min/max, finite numbers, unit normals and quaternions,
colours in [0, 1], indices in range). Geometry: no NaN or degenerate
triangles; the planet and the ocean closed 2-manifolds of genus 0, facing
outwards, their normals on the outer side; LOD nesting; radii within the
preset's radius and maximum deformation; instances on the surface and above
the sea. Elements are named by JSON pointer.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..gltf import validate
from ..gltf.accessors import read_accessor
from ..gltf.constants import (
    BIOME_ATTRIBUTE,
    BIOMES_KEY,
    FLOAT,
    FLOW_ATTRIBUTE,
    LOD_KEY,
    NORMALIZE_DIVISORS,
    ROLE_KEY,
    TRIANGLES,
)
from ..gltf.document import GltfError, GltfFile, load
from ..gltf.extensions.msft_lod import MAX_LEVELS
from ..gltf.graph import lod_groups, node_level
from ..gltf.transforms import transform_points
from ..gltf.validate import accessor_usage
from ..gltf.walk import Draw, draws
from ..guarded import clip
from ..scene import Role
from . import geometry as geo
from .images import check_images
from .report import CheckRun
from .runner import Emit, fmt_list, fmt_point, run_check
from .water import Ground, Soup, check_biome_values, check_clear, check_lakes, check_rivers

# Roles whose meshes are closed spheres: the planet (its LOD chain, the albedo-baked
# copy) and the ocean. Instances on the ground, and those above it.
PLANETS = (Role.PLANET, Role.ALBEDO)
CLOSED = (*PLANETS, Role.OCEAN)
ABOVE_GROUND = (Role.AIRBORNE, Role.RING)
# How far an instance's base may sit from the LOD0 surface: a fraction of the planet
# radius, plus fractions of the instance's own size (bases may sink a little).
SURFACE_TOLERANCE = 0.005
SIZE_ABOVE, SIZE_BELOW = 0.1, 0.5
UNIT_TOLERANCE = 0.0067  # |length - 1| of normals and quaternions (glTF-Validator's)
RADIUS_TOLERANCE = 1e-5  # relative, float32 rounding of radii

MeshItem = Draw  # a placed triangle primitive (gltf/walk.py), as the checks see it


@dataclass
class Facts:
    """Shared, content-addressed results (the per-LOD files repeat the main file's meshes)."""

    cache: dict = field(default_factory=dict)

    def get(self, kind: str, item: Draw, compute):
        h = hashlib.sha1(kind.encode())
        h.update(np.ascontiguousarray(item.world).tobytes())
        for a in (item.positions, item.indices, item.normals):
            h.update(b"-" if a is None else np.ascontiguousarray(a).tobytes())
        key = h.hexdigest()
        if key not in self.cache:
            self.cache[key] = compute()
        return self.cache[key]


def mesh_items(gf: GltfFile) -> list[Draw]:
    """Every triangle primitive of every node drawn at some LOD, once each."""
    return draws(gf, None)


# --- structure --------------------------------------------------------------------


def _extension_sites(value, pointer: str, out: dict[str, str]) -> None:
    if isinstance(value, dict):
        extensions = value.get("extensions")
        for name in extensions if isinstance(extensions, dict) else ():
            out.setdefault(name, f"{pointer}/extensions/{name}")
        for key, child in value.items():
            _extension_sites(child, f"{pointer}/{key}", out)
    elif isinstance(value, list):
        for i, child in enumerate(value):
            _extension_sites(child, f"{pointer}/{i}", out)


def _shown(name: object) -> str:
    return name if isinstance(name, str) and len(name) <= 80 else clip(name)


def check_extensions(gf: GltfFile, emit: Emit) -> None:
    """Every extension present is declared in extensionsUsed; required ones are used."""
    sites: dict[str, str] = {}
    _extension_sites(gf.doc, "", sites)
    used = gf.doc.get("extensionsUsed")
    required = gf.doc.get("extensionsRequired")
    used = set(x for x in used if isinstance(x, str)) if isinstance(used, list) else set()
    for name, pointer in sorted(sites.items()):
        if name not in used:
            emit(
                pointer,
                f"extension {_shown(name)} is present but not declared; expected "
                "it in extensionsUsed",
            )
    for i, name in enumerate(required if isinstance(required, list) else []):
        if not isinstance(name, str) or name not in used:
            emit(
                f"/extensionsRequired/{i}", f"{_shown(name)} is required but not in extensionsUsed"
            )


ROLE_NAMES = tuple(r.value for r in Role)


def check_nodes(gf: GltfFile, emit: Emit) -> None:
    """Node rotations are unit quaternions (the schema checks only their range); the
    role and level a node records (``extras.role``, ``extras.lod``) are ones planetbake
    writes: a known role's name, a level 0..MAX_LEVELS (a reader would drop either
    silently and take the node for something else)."""
    nodes = gf.doc.get("nodes")
    for i, node in enumerate(nodes if isinstance(nodes, list) else []):
        extras = node.get("extras") if isinstance(node, dict) else None
        if isinstance(extras, dict) and ROLE_KEY in extras:
            if not isinstance(extras[ROLE_KEY], str) or extras[ROLE_KEY] not in ROLE_NAMES:
                emit(
                    f"/nodes/{i}/extras/{ROLE_KEY}",
                    f"is {clip(extras[ROLE_KEY])}; expected one of {', '.join(ROLE_NAMES)}",
                )
        if isinstance(extras, dict) and LOD_KEY in extras and node_level(node) is None:
            emit(
                f"/nodes/{i}/extras/{LOD_KEY}",
                f"is {clip(extras[LOD_KEY])}; expected a level 0..{MAX_LEVELS}",
            )
        q = node.get("rotation") if isinstance(node, dict) else None
        if not isinstance(q, list) or len(q) != 4:
            continue
        if not all(isinstance(x, int | float) and not isinstance(x, bool) for x in q):
            continue  # a schema problem
        length = float(np.sqrt(sum(float(x) * float(x) for x in q)))
        if abs(length - 1.0) > UNIT_TOLERANCE:
            emit(
                f"/nodes/{i}/rotation",
                f"quaternion of length {length:.6g}; expected a "
                f"unit quaternion (within {UNIT_TOLERANCE})",
            )


def check_buffers(gf: GltfFile, emit: Emit) -> None:
    """Buffer lengths against the bytes there, views inside buffers, accessors inside
    views, offsets aligned (4 bytes for views and vertex data, the component size
    for every accessor): the reader's layout rules (gltf/validate.py)."""
    for pointer, message in validate.layout_problems(gf):
        emit(pointer, message)


def check_reader(gf: GltfFile, emit: Emit) -> None:
    """What the reader refuses beyond the schema and the layout: MSFT_lod id lists it
    cannot follow, recorded LOD levels that disagree with the layout, instancing attributes of the wrong type or count, primitives
    whose attributes disagree, a scene over the memory budget."""
    for kind, pointer, message in validate.problems(gf):
        if kind in ("lod", "levels", "instancing", "counts", "budget"):
            emit(pointer, message)


def check_accessors(gf: GltfFile, emit: Emit) -> None:
    """Exact min/max from the data, finite floats, unit normals and quaternions,
    colours in [0, 1], indices below the vertex count."""
    doc = gf.doc
    try:
        validate.readable(gf)
    except GltfError:
        return  # the structure checks name why no data is read from this file
    usage = accessor_usage(doc)
    data: dict[int, np.ndarray] = {}
    for k, acc in enumerate(doc.get("accessors") or []):
        pointer = f"/accessors/{k}"
        try:
            raw = read_accessor(gf, k, normalize=False)
        except GltfError as exc:  # a sparse index outside the accessor
            emit(exc.pointer or pointer, exc.detail)
            continue
        data[k] = raw
        floats = raw.dtype == np.float32
        if floats:
            bad = geo.non_finite_rows(raw)
            if len(bad):
                emit(
                    pointer,
                    f"{len(bad)} of {len(raw)} elements hold NaN or infinity, first "
                    f"element {bad[0]} = {fmt_point(raw[bad[0]])}; expected finite numbers",
                )
        if usage.get(k) == "POSITION" and ("min" not in acc or "max" not in acc):
            emit(pointer, "a POSITION accessor needs min and max; they are missing")
        for key, fn in (("min", np.nanmin), ("max", np.nanmax)):
            if key not in acc or not len(raw) or not isinstance(acc[key], list):
                continue
            if acc.get("normalized"):
                continue  # planetbake writes none; their bounds' units vary between tools
            with np.errstate(all="ignore"):
                actual = fn(raw.astype(np.float64) if floats else raw, axis=0)
            declared = acc[key]
            if len(declared) != raw.shape[1] or any(
                float(d) != float(a) for d, a in zip(declared, actual, strict=False)
            ):
                emit(
                    f"{pointer}/{key}",
                    f"is {fmt_list(declared)}, the data gives "
                    f"{fmt_list([float(a) for a in actual])}; expected the exact {key}imum",
                )
        semantic = usage.get(k, "")
        if semantic == "NORMAL" and floats:
            length = np.linalg.norm(raw.astype(np.float64), axis=1)
            bad = np.flatnonzero(np.abs(length - 1.0) > UNIT_TOLERANCE)
            if len(bad):
                emit(
                    pointer,
                    f"NORMAL: {len(bad)} vectors are not unit length, first element "
                    f"{bad[0]} has length {length[bad[0]]:.6g}; expected 1 within "
                    f"{UNIT_TOLERANCE}",
                )
        if semantic == "instance ROTATION" and floats:
            length = np.linalg.norm(raw.astype(np.float64), axis=1)
            bad = np.flatnonzero(np.abs(length - 1.0) > UNIT_TOLERANCE)
            if len(bad):
                emit(
                    pointer,
                    f"ROTATION: {len(bad)} quaternions are not unit length, first "
                    f"element {bad[0]}; expected unit quaternions",
                )
        if semantic.startswith("COLOR_") and floats:
            bad = np.flatnonzero(((raw < 0) | (raw > 1)).any(axis=1))
            if len(bad):
                emit(
                    pointer,
                    f"{semantic}: {len(bad)} colours outside [0, 1], first element "
                    f"{bad[0]} = {fmt_point(raw[bad[0]])}",
                )
    for m, mesh in enumerate(doc.get("meshes") or []):
        for p, prim in enumerate(mesh.get("primitives") or []):
            idx, pos = prim.get("indices"), (prim.get("attributes") or {}).get("POSITION")
            if idx not in data or pos not in data:
                continue
            n = len(data[pos])
            flat = data[idx].reshape(-1)
            if flat.size and int(flat.max()) >= n:
                first = int(np.flatnonzero(flat >= n)[0])
                emit(
                    f"/meshes/{m}/primitives/{p}/indices",
                    f"index {int(flat[first])} at position {first} is past the {n} vertices",
                )
            if prim.get("mode", TRIANGLES) == TRIANGLES and flat.size % 3:
                emit(
                    f"/meshes/{m}/primitives/{p}/indices",
                    f"{flat.size} indices do not make whole triangles",
                )


# --- geometry ---------------------------------------------------------------------


def check_triangles(items: list[MeshItem], facts: Facts, emit: Emit) -> None:
    """No NaN or infinite corners, no zero-area triangles."""
    for it in items:
        tri = it.triangles()
        pos_ptr = f"/accessors/{(it.attributes or {}).get('POSITION')}"
        bad = facts.get("nonfinite", it, lambda tri=tri: geo.non_finite_rows(tri.reshape(-1, 9)))
        if len(bad):
            emit(
                pos_ptr,
                f"{it.label()}: {len(bad)} of {len(tri)} triangles have a NaN or "
                f"infinite corner, first triangle {bad[0]} = {fmt_point(tri[bad[0]].ravel())}; "
                "expected finite positions",
            )
        degen = facts.get("degenerate", it, lambda tri=tri: geo.degenerate_faces(tri))
        if len(degen):
            emit(
                it.pointer,
                f"{it.label()}: {len(degen)} degenerate (zero-area) triangles, "
                f"first triangle {degen[0]} at {fmt_point(tri[degen[0]][0])}; expected none",
            )


def _closed_surfaces(items: list[MeshItem]) -> list[MeshItem]:
    return [it for it in items if it.role in CLOSED and it.instances is None]


def check_manifold(items: list[MeshItem], facts: Facts, emit: Emit) -> None:
    """The planet and the ocean, welded by exact position, are closed 2-manifolds of
    genus 0: every edge shared by two triangles winding opposite ways, V - E + F = 2."""
    for it in _closed_surfaces(items):
        tri = it.triangles()

        def compute(tri=tri):
            verts, faces = geo.weld(tri)
            return verts, geo.edges(faces, len(verts))

        verts, report = facts.get("edges", it, compute)
        name = it.label()
        if len(report.boundary):
            a, b = report.boundary[0]
            emit(
                it.pointer,
                f"{name} is not closed: {len(report.boundary)} boundary edges "
                f"(a hole), first from {fmt_point(verts[a])} to {fmt_point(verts[b])}; "
                "expected every edge shared by exactly two triangles",
            )
        if len(report.non_manifold):
            a, b = report.non_manifold[0]
            emit(
                it.pointer,
                f"{name}: {len(report.non_manifold)} edges shared by more than two "
                f"triangles, first at {fmt_point(verts[a])}; expected a 2-manifold",
            )
        if len(report.misoriented):
            a, b = report.misoriented[0]
            emit(
                it.pointer,
                f"{name}: {len(report.misoriented)} edges where neighbouring "
                f"triangles wind the same way (one is flipped), first at {fmt_point(verts[a])};"
                " expected consistent winding",
            )
        if report.closed_manifold and report.euler != 2:
            emit(
                it.pointer,
                f"{name}: Euler characteristic V - E + F = {report.euler}; expected 2 (a sphere)",
            )


def check_orientation(items: list[MeshItem], facts: Facts, emit: Emit) -> None:
    """The planet and the ocean face outwards, and their normals agree."""
    for it in _closed_surfaces(items):
        tri = it.triangles()
        name = it.label()
        inward = facts.get("inward", it, lambda tri=tri: geo.inward_faces(tri))
        if len(inward):
            emit(
                it.pointer,
                f"{name}: {len(inward)} of {len(tri)} triangles face the centre "
                f"(clockwise seen from outside), first triangle {inward[0]}; expected "
                "counter-clockwise winding, facing outwards",
            )
        normals = it.corner_normals()
        if normals is None:
            continue
        # A soup carries face normals; an indexed mesh smooth ones (averaged over faces).
        smooth = it.indices is not None
        test = geo.smooth_normals_against if smooth else geo.normals_against_winding
        against = facts.get("against", it, lambda t=test, tri=tri, n=normals: t(tri, n))
        if len(against):
            emit(
                f"/accessors/{(it.attributes or {}).get('NORMAL')}",
                f"{name}: NORMAL points against "
                f"the winding in {len(against)} of {len(tri)} triangles, first triangle "
                f"{against[0]}; expected normals on the outer side",
            )


def check_lod_nesting(gf: GltfFile, items: list[MeshItem], emit: Emit) -> None:
    """Every vertex of LOD i + 1 is a vertex of LOD i (the icosphere's shared midpoints).

    Only the planet's chain nests; asset LODs are simplified, which moves vertices.
    """
    by_node = {it.node: it for it in items if it.lod is not None}
    owners = {it.lod[0] for it in items if it.lod is not None and it.role in PLANETS}
    for group in lod_groups(gf.doc):
        if group.node not in owners:
            continue
        chain = list(group.levels)
        if len(chain) < 2:
            continue
        for level in range(len(chain) - 1):
            fine, coarse = by_node.get(chain[level]), by_node.get(chain[level + 1])
            if fine is None or coarse is None:
                continue
            missing = geo.missing_vertices(coarse.positions, fine.positions)
            if len(missing):
                p = coarse.positions[missing[0]]
                emit(
                    f"/nodes/{chain[level + 1]}",
                    f"{coarse.name} (LOD{level + 1}): "
                    f"{len(missing)} of {len(coarse.positions)} vertices are not "
                    f"vertices of LOD{level}, first {fmt_point(p)}; expected every coarser "
                    "vertex among the finer level's",
                )


def preset_shape(gf: GltfFile) -> tuple[float, float, float, bool] | None:
    """``geometry.planet_shape`` of asset.extras.preset."""
    try:
        return geo.planet_shape(gf.doc["asset"]["extras"]["preset"])
    except (TypeError, KeyError):
        return None


def quantization_error(gf: GltfFile, it: MeshItem) -> float:
    """How far quantisation may move a vertex of ``it``, in scene units: half a grid
    step along each axis (KHR_mesh_quantization's integer POSITION, dequantised by
    the node transform), 0 for float positions."""
    accessors = gf.doc.get("accessors") or []
    index = (it.attributes or {}).get("POSITION")
    acc = accessors[index] if isinstance(index, int) and 0 <= index < len(accessors) else {}
    kind = acc.get("componentType", FLOAT)
    if kind == FLOAT or kind not in NORMALIZE_DIVISORS:
        return 0.0
    unit = 1.0 / NORMALIZE_DIVISORS[kind] if acc.get("normalized") else 1.0
    grow = float(np.linalg.svd(it.world[:3, :3], compute_uv=False).max())
    return 0.5 * float(np.sqrt(3.0)) * unit * grow


def check_bounds(gf: GltfFile, items: list[MeshItem], emit: Emit) -> None:
    """Planet radii within radius * (1 +- max_deformation), the ocean at sea level
    (each within float32 rounding and, for quantised positions, half a grid step)."""
    shape = preset_shape(gf)
    surfaces = _closed_surfaces(items)
    if not surfaces:
        return
    if shape is None:
        emit(
            "/asset/extras/preset",
            "missing or incomplete: the planet's radius and "
            "max_deformation are needed to check its bounds",
        )
        return
    radius, deform, sea, _ = shape
    for it in surfaces:
        tol = RADIUS_TOLERANCE * radius + quantization_error(gf, it)
        r = geo.radii(transform_points(it.world, it.positions))
        if it.role in PLANETS:
            lo, hi = radius * (1 - deform) - tol, radius * (1 + deform) + tol
            what = f"radius {radius:g} * (1 +- max_deformation {deform:g})"
        else:
            lo, hi = sea - tol, sea + tol
            what = f"the sea level radius {sea:.6g}"
        bad = np.flatnonzero(np.isfinite(r) & ((r < lo) | (r > hi)))
        if len(bad):
            emit(
                f"/accessors/{(it.attributes or {}).get('POSITION')}",
                f"{it.label()}: {len(bad)} "
                f"vertices outside {lo:.6g}..{hi:.6g}, first vertex {bad[0]} at radius "
                f"{r[bad[0]]:.6g}; expected {what}",
            )


def _instance_size(it: MeshItem) -> np.ndarray:
    """(k,) how far each instance reaches from its base, in scene units."""
    reach = float(np.nanmax(geo.radii(it.positions))) if len(it.positions) else 0
    grow = float(np.linalg.svd(it.world[:3, :3], compute_uv=False).max())
    assert it.instances is not None
    return np.abs(it.instances.scales).max(axis=1).astype(np.float64) * reach * grow


def check_instances(gf: GltfFile, items: list[MeshItem], emit: Emit) -> None:
    """Ground instances (role ground, or none recorded) stand on the LOD0 surface and
    above the sea; airborne and ring ones (clouds, ring rocks) are above the ground."""
    placed = [it for it in items if it.instances is not None and it.instances.count]
    planet = next((it for it in items if it.role in PLANETS and (it.lod or (0, 0))[1] == 0), None)
    if not placed or planet is None:
        return
    tri = transform_points(planet.world, planet.triangles().reshape(-1, 3)).reshape(-1, 3, 3)
    shape = preset_shape(gf)
    radius = shape[0] if shape else float(np.nanmax(geo.radii(tri.reshape(-1, 3))))
    ocean = any(it.role == Role.OCEAN for it in items) or bool(shape and shape[3])
    sea = shape[2] if shape else None
    for it in placed:
        assert it.instances is not None
        base = transform_points(it.world, it.instances.positions)
        r = geo.radii(base)
        surface = geo.ground_radius(tri, base)
        size = _instance_size(it)
        attrs = f"/nodes/{it.node}/extensions/EXT_mesh_gpu_instancing/attributes/TRANSLATION"
        if it.role in ABOVE_GROUND:  # by the role written, never the name
            bad = np.flatnonzero(np.isfinite(surface) & (r <= surface))
            if len(bad):
                i = bad[0]
                emit(
                    attrs,
                    f"{it.name}: {len(bad)} of {len(r)} instances are inside the planet, "
                    f"first instance {i} at radius {r[i]:.6g} under the surface at "
                    f"{surface[i]:.6g}; expected above the ground",
                )
            continue
        above = r - surface
        tol = SURFACE_TOLERANCE * radius
        floating = np.flatnonzero(np.isfinite(above) & (above > tol + SIZE_ABOVE * size))
        sunk = np.flatnonzero(np.isfinite(above) & (-above > tol + SIZE_BELOW * size))
        missed = np.flatnonzero(~np.isfinite(surface) & np.isfinite(r))
        for kind, bad in (("float above", floating), ("are sunk below", sunk)):
            if len(bad):
                i = bad[0]
                emit(
                    attrs,
                    f"{it.name}: {len(bad)} of {len(r)} instances {kind} the surface, "
                    f"first instance {i} at {fmt_point(base[i])}, {abs(above[i]):.4g} "
                    f"{'above' if above[i] > 0 else 'below'} it (radius {r[i]:.6g}, surface "
                    f"{surface[i]:.6g}); expected on the LOD0 surface within "
                    f"{tol + (SIZE_ABOVE if above[i] > 0 else SIZE_BELOW) * size[i]:.4g}",
                )
        if len(missed):
            emit(
                attrs,
                f"{it.name}: {len(missed)} instances are over no triangle of the "
                f"planet, first instance {missed[0]}; expected on the surface",
            )
        if ocean and sea is not None:
            dry = sea - RADIUS_TOLERANCE * sea - quantization_error(gf, planet)
            wet = np.flatnonzero(np.isfinite(surface) & (surface < dry))
            if len(wet):
                i = wet[0]
                emit(
                    attrs,
                    f"{it.name}: {len(wet)} of {len(r)} instances stand under the sea, "
                    f"first instance {i} where the ground is at {surface[i]:.6g}; expected "
                    f"ground above the sea level radius {sea:.6g}",
                )


def _soup(gf: GltfFile, it: MeshItem) -> Soup:
    """A water mesh's corners in scene space and, for a river, its _FLOW per corner."""
    corners = transform_points(it.world, it.triangles().reshape(-1, 3)).reshape(-1, 3, 3)
    flow = None
    index = (it.attributes or {}).get(FLOW_ATTRIBUTE)
    if index is not None:
        values = np.asarray(read_accessor(gf, index), np.float64).reshape(-1)
        flow = (
            values[: len(values) // 3 * 3].reshape(-1, 3)
            if it.indices is None
            else values[it.indices]
        )
    return Soup(it.label(), it.pointer, corners, flow)


def water_items(items: list[MeshItem]) -> tuple[list[MeshItem], list[MeshItem]]:
    """(rivers, lakes) drawn at LOD0, by the role written."""
    rivers = [it for it in items if it.role == Role.RIVER and it.instances is None]
    lakes = [it for it in items if it.role == Role.LAKE and it.instances is None]
    return rivers, lakes


def ground_of(gf: GltfFile, items: list[MeshItem]) -> Ground | None:
    """The planet's LOD0 surface, the sea level and the tolerance's scale."""
    planet = next((it for it in items if it.role in PLANETS and (it.lod or (0, 0))[1] == 0), None)
    if planet is None:
        return None
    tri = transform_points(planet.world, planet.triangles().reshape(-1, 3)).reshape(-1, 3, 3)
    shape = preset_shape(gf)
    radius = shape[0] if shape else float(np.nanmax(geo.radii(tri.reshape(-1, 3))))
    sea = shape[2] if shape else None
    return Ground(tri, sea, radius, quantization_error(gf, planet))


def check_water(gf: GltfFile, items: list[MeshItem], emit: Emit) -> None:
    """Rivers descend to the sea or a lake, lakes are flat in their basins, and no
    ground instance stands in either (check/water.py)."""
    rivers, lakes = water_items(items)
    if not rivers and not lakes:
        return
    ground = ground_of(gf, items)
    if ground is None:
        emit("/nodes", "has rivers or lakes but no planet at LOD0 to hold them")
        return
    slack = max([ground.slack, *(quantization_error(gf, it) for it in rivers + lakes)])
    ground = Ground(ground.triangles, ground.sea, ground.radius, slack)
    lake_soups = [_soup(gf, it) for it in lakes]
    river_soups = [_soup(gf, it) for it in rivers]
    for soup in river_soups:
        check_rivers(soup, lake_soups, ground, emit)
    for soup in lake_soups:
        check_lakes(soup, ground, emit)
    placed = [it for it in items if it.role == Role.GROUND]
    bases = []
    for it in placed:
        if it.instances is None:
            continue
        attrs = f"/nodes/{it.node}/extensions/EXT_mesh_gpu_instancing/attributes/TRANSLATION"
        bases.append((it.name, attrs, transform_points(it.world, it.instances.positions)))
    plain = [it for it in placed if it.instances is None]
    if plain:  # instances as plain nodes (godot, unreal): each node's origin is its base
        origins = np.array([it.world[:3, 3] for it in plain], np.float64)
        bases.append(("ground instances (plain nodes)", f"/nodes/{plain[0].node}", origins))
    check_clear(bases, river_soups + lake_soups, emit, slack)


def check_biomes(gf: GltfFile, items: list[MeshItem], emit: Emit) -> None:
    """Every _BIOME value is an index into its mesh's extras.biomes."""
    meshes = gf.doc.get("meshes") or []
    seen: set[str] = set()
    for it in items:
        index = (it.attributes or {}).get(BIOME_ATTRIBUTE)
        if index is None or it.pointer in seen:
            continue
        seen.add(it.pointer)
        mesh = int(it.pointer.split("/")[2])
        extras = meshes[mesh].get("extras") if isinstance(meshes[mesh], dict) else None
        names = extras.get(BIOMES_KEY) if isinstance(extras, dict) else None
        values = read_accessor(gf, index, normalize=False)
        check_biome_values(it.label(), f"/meshes/{mesh}/extras/{BIOMES_KEY}", values, names, emit)


def check_gltf(folder: Path, rel: str, facts: Facts) -> tuple[list[CheckRun], GltfFile | None]:
    """Every check of the glTF file ``folder / rel``; also the file, when it could be read."""
    holder: dict = {}

    def container(emit: Emit) -> None:
        gf = load(folder / rel, rel, root=folder)
        holder["gf"] = gf
        for element, message in gf.problems:
            emit(element, message)

    runs = [run_check("gltf.container", rel, container)]
    gf = holder.get("gf")
    if gf is None:
        return runs, None
    problems = validate.problems(gf)

    def schema_of(kind: str):
        def fn(emit: Emit) -> None:
            for k, pointer, message in problems:
                if k == kind:
                    emit(pointer, message)

        return fn

    runs.append(run_check("gltf.schema", rel, schema_of("schema")))
    runs.append(run_check("gltf.references", rel, schema_of("reference")))
    runs.append(run_check("gltf.extensions", rel, lambda e: check_extensions(gf, e)))
    runs.append(run_check("gltf.nodes", rel, lambda e: check_nodes(gf, e)))
    runs.append(run_check("gltf.buffers", rel, lambda e: check_buffers(gf, e)))
    runs.append(run_check("gltf.reader", rel, lambda e: check_reader(gf, e)))
    runs.append(run_check("gltf.accessors", rel, lambda e: check_accessors(gf, e)))
    runs.append(run_check("gltf.images", rel, lambda e: check_images(gf, folder, e)))
    try:
        validate.readable(gf)
    except GltfError:
        return runs, gf  # the findings above say why; no geometry is read from it

    def gather(emit: Emit) -> None:
        holder["items"] = mesh_items(gf)

    read = run_check("geometry.read", rel, gather)
    if read.findings:
        return [*runs, read], gf
    items = holder["items"]
    runs += [
        run_check("geometry.triangles", rel, lambda e: check_triangles(items, facts, e)),
        run_check("geometry.manifold", rel, lambda e: check_manifold(items, facts, e)),
        run_check("geometry.orientation", rel, lambda e: check_orientation(items, facts, e)),
        run_check("geometry.lod_nesting", rel, lambda e: check_lod_nesting(gf, items, e)),
        run_check("geometry.bounds", rel, lambda e: check_bounds(gf, items, e)),
        run_check("geometry.instances", rel, lambda e: check_instances(gf, items, e)),
        run_check("water", rel, lambda e: check_water(gf, items, e)),
        run_check("biomes", rel, lambda e: check_biomes(gf, items, e)),
    ]
    return runs, gf
