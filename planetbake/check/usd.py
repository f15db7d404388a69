"""Checks of USD layers: opening and composing, every usd-core validator on every
LOD variant, and the geometry the validators do not look at (finite points,
indices in range, primvar counts against their interpolation, extents, bound
materials, PointInstancer arrays, instances on the planet's surface).

What a prim is for comes from its Role in customData (``planetbake:role``, on
the prim or its nearest ancestor that has one, as writers/usd.py writes it):
the planet, the ocean, ground, airborne and ring instancers are found by role,
never by name, so a species named "ringwood" is still checked as ground.

No file reaches pxr before it passed the rules of ``guarded``: a regular file,
inside the bake folder with every symlink resolved, within the size limit. The
root layer and every layer it composes (sublayers, references, payloads) are
checked this way, layer by layer with Sdf, before the stage is composed, so a
FIFO or a symlink out of the folder is a finding, never a hang or a read;
textures the layers name are held to the same rules.

What a layer's target promises (its customLayerData ``target``, written by
writers/usd.py) is checked too (``usd.layout``): the LOD layout (the variant
set's name, variants LOD0.. in order, each holding the one mesh where the layout
puts it; for Unreal's ``LOD`` that mesh is the asset root's only Mesh child, named
like the variant), the instancing style (PointInstancers, or groups of
instanceable references and no PointInstancer), colliders (guide-purpose Meshes
with UsdPhysics CollisionAPI and MeshCollisionAPI) and a contiguous model
hierarchy (every component's ancestors groups or assemblies). With the bake's
manifest, the main layer's planet faces per LOD and instances per instancer
must match it (``usd.counts``).

pxr is imported inside the functions. Elements are prim paths, with the
variant selection in braces where one was made, for example
``/earthlike/planet{lod=LOD2}/Geom/mesh``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..formats import suffixes
from ..guarded import LIMITS, UnsafeInputError, check_file
from ..scene import Role
from ..writers.usd import APPROXIMATION, COLLIDERS, LOD_LAYOUTS, ROLE_KEY
from . import geometry as geo
from .report import CheckRun
from .runner import Emit, fmt_point, once, run_check

LOD_SETS = tuple(layout.variant_set for layout in LOD_LAYOUTS.values())
MODEL_PARENTS = ("group", "assembly")  # what a model's parent must be (USD's model hierarchy)
USD_LAYERS = (".usd", *suffixes("usd"))  # .usd: a layer a file may reference
# Validator error types that fail the check (Info does not).
FAILING = ("Error", "Warn")
INSTANCER_ROLES = (Role.GROUND, Role.AIRBORNE, Role.RING)
# A ground instance may sit this fraction of the planet's radius off the LOD0 surface.
SURFACE_TOLERANCE = 0.05
SEA_TOLERANCE = 1e-5  # relative: float32 rounding of the ocean's radius


def lod_prims(stage) -> list[tuple[Any, str]]:
    """(prim, variant set name) for every prim with a LOD variant set of any layout.

    Instances (instanceable references) are left out: they share their asset's
    prototype, whose variants the asset's own layer is checked on, and selecting a
    variant on each of thousands would compose a prototype per selection."""
    out = []
    for prim in stage.Traverse():
        if prim.IsInstance():
            continue
        vsets = prim.GetVariantSets()
        out += [(prim, name) for name in LOD_SETS if vsets.HasVariantSet(name)]
    return out


def _selections(stage):
    """Yield a label for every LOD variant, selecting it in the session layer first
    ('' for the stage as authored, when no prim has a LOD variant set)."""
    from pxr import Usd

    prims = lod_prims(stage)
    if not prims:
        yield {}
        return
    for prim, set_name in prims:
        vset = prim.GetVariantSets().GetVariantSet(set_name)
        for name in vset.GetVariantNames():
            with Usd.EditContext(stage, stage.GetSessionLayer()):
                vset.SetVariantSelection(name)
            yield {str(prim.GetPath()): (set_name, name)}
        with Usd.EditContext(stage, stage.GetSessionLayer()):
            vset.ClearVariantSelection()


def _where(path: str, selection: dict[str, tuple[str, str]]) -> str:
    for prim, (set_name, name) in selection.items():
        if path == prim or path.startswith(prim + "/"):
            return f"{prim}{{{set_name}={name}}}{path[len(prim) :]}"
    return path


def guard(path: Path, root: Path, limit: int = LIMITS["usd"]) -> None:
    """``guarded.read_bytes``' rules without reading (pxr opens the file itself):
    ``path`` resolved lies in ``root``, is a regular file (opened non-blocking, so
    a FIFO cannot hang) and holds at most ``limit`` bytes. Raises UnsafeInputError
    naming ``path`` relative to ``root``."""
    shown = os.path.relpath(path, root)
    check_file(path, limit=limit, root=root, shown=shown, root_name="the bake folder")


def guard_layers(path: Path, root: Path) -> list[str]:
    """Guard ``path`` and, opening each layer alone with Sdf (which composes
    nothing), every layer it reaches through sublayers, references and payloads.
    Raises UnsafeInputError for the first layer that fails. Other asset paths
    (textures) are guarded too, under the texture limit; pxr does not read them
    while composing, so their problems come back as messages, the stage still
    opens. Files inside a .usdz package are guarded by the package itself."""
    from pxr import Sdf, Tf, UsdUtils

    todo, seen, problems = [path], set(), []
    while todo:
        here = todo.pop()
        if here in seen:
            continue
        seen.add(here)
        guard(here, root)
        try:
            layer = Sdf.Layer.FindOrOpen(str(here))
            if layer is None:
                continue  # not USD: Usd.Stage.Open reports it
            sublayers, references, payloads = UsdUtils.ExtractExternalReferences(str(here))
        except Tf.ErrorException:
            continue  # a corrupt layer: Usd.Stage.Open reports it
        for dep in (*sublayers, *references, *payloads):
            resolved = Sdf.ComputeAssetPathRelativeToLayer(layer, dep)
            if not resolved or "[" in resolved:  # package-relative: inside a guarded .usdz
                continue
            if Path(resolved).suffix.lower() in USD_LAYERS:
                todo.append(Path(resolved))
                continue
            try:
                guard(Path(resolved), root, LIMITS["texture"])
            except UnsafeInputError as exc:
                problems.append(
                    f"{exc.path} (named by {os.path.relpath(here, root)}): {exc.reason}"
                )
    return problems


def _open(path: Path, emit: Emit, root: Path | None = None):
    from pxr import Tf, Usd

    try:
        for problem in guard_layers(path, path.parent if root is None else root):
            emit("", problem)
    except UnsafeInputError as exc:
        emit("", f"not opened: {exc}")
        return None
    try:
        stage = Usd.Stage.Open(str(path))
    except Tf.ErrorException as exc:
        emit("", f"does not open as a USD stage: {str(exc).strip().splitlines()[-1][:300]}")
        return None
    if stage is None:
        emit("", "does not open as a USD stage")
        return None
    for err in stage.GetCompositionErrors():
        emit("", f"composition error: {str(err).strip()}")
    return stage


def check_validators(stage, emit: Emit) -> None:
    """Every validator usd-core ships: on the whole stage as authored (instance proxies
    included), then on the subtree of each prim with a LOD variant set, once per variant
    (the rest of the stage does not change with the selection, and re-validating
    thousands of instanceable references per variant would take minutes)."""
    from pxr import Usd, UsdValidation

    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    context = UsdValidation.ValidationContext(validators)
    emit = once(emit)  # an error outside the variant sets repeats for every selection

    def report(errors, selection: dict[str, tuple[str, str]]) -> None:
        for error in errors:
            if error.GetType().displayName not in FAILING:
                continue
            sites = [s for s in error.GetSites() if s.IsValid()]
            path = ""
            if sites and (sites[0].IsPrim() or sites[0].IsProperty()):
                prim = sites[0].GetPrim()
                path = str(
                    sites[0].GetProperty().GetPath() if sites[0].IsProperty() else prim.GetPath()
                )
            emit(_where(path, selection), f"{error.GetName()}: {error.GetMessage()}")

    report(context.Validate(stage), {})
    for selection in _selections(stage):
        for path in selection:
            report(context.Validate(Usd.PrimRange(stage.GetPrimAtPath(path))), selection)


def _array(value) -> np.ndarray:
    return np.asarray(value) if value is not None else np.zeros((0,))


def _expected_count(interpolation: str, points: int, faces: int, corners: int) -> int:
    return {
        "constant": 1,
        "uniform": faces,
        "vertex": points,
        "varying": points,
        "faceVarying": corners,
    }.get(interpolation, -1)


def _check_mesh(mesh, element: str, emit: Emit) -> None:
    from pxr import UsdGeom, UsdShade

    points = _array(mesh.GetPointsAttr().Get())
    counts = _array(mesh.GetFaceVertexCountsAttr().Get())
    indices = _array(mesh.GetFaceVertexIndicesAttr().Get())
    if points.size and not np.isfinite(points).all():
        bad = geo.non_finite_rows(points.reshape(len(points), -1))
        emit(
            element + ".points",
            f"{len(bad)} points are NaN or infinite, first point {bad[0]} "
            f"= {fmt_point(points[bad[0]])}; expected finite numbers",
        )
    if counts.sum() != len(indices):
        emit(
            element + ".faceVertexCounts",
            f"sum to {int(counts.sum())}, but there are {len(indices)} faceVertexIndices",
        )
    if len(indices) and (indices.min() < 0 or indices.max() >= len(points)):
        emit(element + ".faceVertexIndices", f"an index is outside the {len(points)} points")
    faces, corners = len(counts), len(indices)
    normals = mesh.GetNormalsAttr()
    if normals.HasAuthoredValue():
        n = len(_array(normals.Get()))
        want = _expected_count(mesh.GetNormalsInterpolation(), len(points), faces, corners)
        if n != want:
            emit(
                element + ".normals",
                f"{n} normals for interpolation "
                f"'{mesh.GetNormalsInterpolation()}'; expected {want}",
            )
    for primvar in UsdGeom.PrimvarsAPI(mesh).GetPrimvarsWithAuthoredValues():
        want = _expected_count(primvar.GetInterpolation(), len(points), faces, corners)
        values = len(_array(primvar.Get()))
        name = f"{element}.{primvar.GetPrimvarName()}"
        if primvar.IsIndexed():
            # An indexed primvar: one index per element, each naming one of the values.
            index = _array(primvar.GetIndices())
            if want >= 0 and len(index) != want:
                emit(
                    name + ":indices",
                    f"{len(index)} indices for interpolation "
                    f"'{primvar.GetInterpolation()}'; expected {want}",
                )
            if len(index) and (index.min() < 0 or index.max() >= values):
                emit(name + ":indices", f"an index is outside the {values} values")
            continue
        if want >= 0 and values != want:
            emit(
                name,
                f"{values} values for interpolation '{primvar.GetInterpolation()}'; "
                f"expected {want}",
            )
    extent = _array(mesh.GetExtentAttr().Get())
    if points.size and np.isfinite(points).all():
        bounds = np.array([points.min(axis=0), points.max(axis=0)])
        if extent.shape != (2, 3) or not np.array_equal(extent, bounds):
            emit(element + ".extent", f"is {extent.tolist()}, the points give {bounds.tolist()}")
    binding = UsdShade.MaterialBindingAPI(mesh.GetPrim())
    if mesh.GetPrim().HasRelationship("material:binding"):
        material, _ = binding.ComputeBoundMaterial()
        if not material:
            targets = mesh.GetPrim().GetRelationship("material:binding").GetTargets()
            emit(
                element + ".material:binding",
                f"targets {[str(t) for t in targets]}, which "
                "is not a Material; expected the binding to resolve",
            )


def _check_instancer(inst, element: str, emit: Emit) -> np.ndarray | None:
    """Array consistency of a PointInstancer; its positions (k, 3) in world space."""

    targets = inst.GetPrototypesRel().GetTargets()
    stage = inst.GetPrim().GetStage()
    for t in targets:
        if not stage.GetPrimAtPath(t):
            emit(element + ".prototypes", f"target {t} does not exist")
    proto = _array(inst.GetProtoIndicesAttr().Get())
    positions = _array(inst.GetPositionsAttr().Get())
    if len(proto) and (proto.min() < 0 or proto.max() >= len(targets)):
        emit(element + ".protoIndices", f"an index is outside the {len(targets)} prototypes")
    for name, attr in (
        ("positions", inst.GetPositionsAttr()),
        ("orientations", inst.GetOrientationsAttr()),
        ("scales", inst.GetScalesAttr()),
    ):
        if attr.HasAuthoredValue():
            n = len(_array(attr.Get()))
            if n != len(proto):
                emit(f"{element}.{name}", f"{n} values for {len(proto)} protoIndices")
    if not len(positions) or not np.isfinite(positions).all():
        if len(positions):
            emit(element + ".positions", "holds NaN or infinity; expected finite numbers")
        return None
    return _world_points(inst.GetPrim(), positions)


def instance_group(prim) -> bool:
    """True for a group of instanceable references (usd_instancing "instanceable"): a
    prim, not a PointInstancer, whose own customData names an instancer Role."""
    from pxr import UsdGeom

    own = prim.GetCustomDataByKey(ROLE_KEY)
    return own in INSTANCER_ROLES and not prim.IsA(UsdGeom.PointInstancer)


def _instance_positions(group, element: str, emit: Emit) -> np.ndarray | None:
    """World positions (k, 3) of the instances (children) of an instance group."""
    from pxr import Usd, UsdGeom

    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    children = list(group.GetChildren())
    if not children:
        return None
    world = np.array(
        [np.array(cache.GetLocalToWorldTransform(c), dtype=np.float64)[3, :3] for c in children]
    )
    if not np.isfinite(world).all():
        emit(element, "an instance's transform holds NaN or infinity; expected finite numbers")
        return None
    return world


def role_of(prim) -> str | None:
    """The Role recorded on ``prim`` or its nearest ancestor (None when none has one)."""
    while prim and not prim.IsPseudoRoot():
        role = prim.GetCustomDataByKey(ROLE_KEY)
        if role is not None:
            return str(role)
        prim = prim.GetParent()
    return None


def _world_points(prim, points: np.ndarray) -> np.ndarray:
    from pxr import Usd, UsdGeom

    xf = UsdGeom.XformCache(Usd.TimeCode.Default()).GetLocalToWorldTransform(prim)
    m = np.array(xf, dtype=np.float64).T  # Gf matrices are row-vector
    return points.astype(np.float64) @ m[:3, :3].T + m[:3, 3]


def check_geometry(stage, emit: Emit) -> None:
    """Meshes and PointInstancers on every LOD variant, each with a known Role;
    instances against the planet's LOD0 (by role): ground ones on its surface and
    not under the ocean, airborne and ring ones outside it."""
    from pxr import UsdGeom

    emit = once(emit)  # prims outside the variant sets repeat for every selection
    planet = None
    sea: float | None = None
    placed: dict[str, tuple[str, np.ndarray]] = {}
    known = {str(r) for r in Role}
    for selection in _selections(stage):
        for prim in stage.Traverse():
            element = _where(str(prim.GetPath()), selection)
            if prim.IsA(UsdGeom.Mesh):
                mesh = UsdGeom.Mesh(prim)
                _check_mesh(mesh, element, emit)
                role = role_of(prim)
                if role not in known:
                    emit(
                        element,
                        f"has role {role!r} (customData {ROLE_KEY} on it or an "
                        f"ancestor); expected one of {sorted(known)}",
                    )
                lod0 = all(v == "LOD0" for _, v in selection.values())
                pts = _array(mesh.GetPointsAttr().Get())
                if role == Role.PLANET and planet is None and lod0 and len(pts):
                    idx = _array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
                    planet = _world_points(prim, pts)[idx]
                elif role == Role.OCEAN and sea is None and len(pts):
                    sea = float(np.median(geo.radii(_world_points(prim, pts))))
            elif prim.IsA(UsdGeom.PointInstancer):
                role = role_of(prim)
                if role not in INSTANCER_ROLES:
                    emit(
                        element,
                        f"has role {role!r} (customData {ROLE_KEY}); expected one "
                        f"of {[str(r) for r in INSTANCER_ROLES]}",
                    )
                    continue
                world = _check_instancer(UsdGeom.PointInstancer(prim), element, emit)
                if world is not None:
                    placed.setdefault(element, (role, world))
            elif instance_group(prim):
                world = _instance_positions(prim, element, emit)
                if world is not None:
                    placed.setdefault(element, (str(role_of(prim)), world))
    if planet is None or not placed:
        return
    scale = float(np.nanmax(geo.radii(planet.reshape(-1, 3))))
    for element, (role, world) in placed.items():
        surface = geo.ground_radius(planet, world)
        r = geo.radii(world)
        if role != Role.GROUND:
            bad = np.flatnonzero(np.isfinite(surface) & (r <= surface))
            if len(bad):
                i = bad[0]
                emit(
                    element + ".positions",
                    f"{len(bad)} of {len(world)} {role} instances are "
                    f"inside the planet, first instance {i} at radius {r[i]:.6g} under the "
                    f"surface at {surface[i]:.6g}; expected above the ground",
                )
            continue
        above = r - surface
        bad = np.flatnonzero(np.isfinite(above) & (np.abs(above) > SURFACE_TOLERANCE * scale))
        if len(bad):
            i = bad[0]
            emit(
                element + ".positions",
                f"{len(bad)} of {len(world)} instances are off the "
                f"planet's surface, first instance {i} {above[i]:+.4g} from it; expected on "
                "the LOD0 surface",
            )
        if sea is not None:
            wet = np.flatnonzero(np.isfinite(surface) & (surface < sea * (1 - SEA_TOLERANCE)))
            if len(wet):
                i = wet[0]
                emit(
                    element + ".positions",
                    f"{len(wet)} of {len(world)} instances stand "
                    f"under the sea, first instance {i} where the ground is at "
                    f"{surface[i]:.6g}; expected ground above the ocean's radius "
                    f"{sea:.6g}",
                )


def promised(stage) -> dict[str, str]:
    """What the root layer says its target promises ({} for a layer without it)."""
    data = stage.GetRootLayer().customLayerData.get("target")
    return {str(k): str(v) for k, v in data.items()} if isinstance(data, dict) else {}


def _check_lod_prim(stage, prim, set_name: str, emit: Emit) -> None:
    """The LOD chain on ``prim`` follows its layout: variants LOD0..LOD<n-1> (LOD0 selected),
    each holding exactly one mesh, at the layout's path; for a layout whose mesh is the
    root's child (Unreal's ``LOD``), that mesh is the prim's only Mesh child."""
    from pxr import Usd, UsdGeom

    layout = next(v for v in LOD_LAYOUTS.values() if v.variant_set == set_name)
    path = str(prim.GetPath())
    vset = prim.GetVariantSets().GetVariantSet(set_name)
    names = list(vset.GetVariantNames())
    want = [f"LOD{i}" for i in range(len(names))]
    if sorted(names) != sorted(want):
        emit(path, f"variant set '{set_name}' holds {names}; expected {want}")
        return
    if vset.GetVariantSelection() != "LOD0":
        emit(path, f"selects {set_name}={vset.GetVariantSelection()!r}; expected LOD0")
    for i, name in enumerate(want):
        with Usd.EditContext(stage, stage.GetSessionLayer()):
            vset.SetVariantSelection(name)
        here = f"{path}{{{set_name}={name}}}"
        meshes = [
            p for p in Usd.PrimRange(prim) if p.IsA(UsdGeom.Mesh) and role_of(p) != Role.COLLIDER
        ]
        mesh_path = prim.GetPath().AppendPath(layout.mesh_path(i))
        if [p.GetPath() for p in meshes] != [mesh_path]:
            emit(
                here,
                f"holds meshes {[str(p.GetPath()) for p in meshes]}; expected one, {mesh_path}",
            )
        if layout.holder is None:
            children = [c.GetName() for c in prim.GetChildren() if c.IsA(UsdGeom.Mesh)]
            if children != [name]:
                emit(here, f"has Mesh children {children}; expected exactly [{name!r}]")
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        vset.ClearVariantSelection()


def _check_collider(prim, element: str, emit: Emit) -> None:
    from pxr import UsdGeom, UsdPhysics

    if not prim.IsA(UsdGeom.Mesh):
        emit(element, f"is a {prim.GetTypeName() or 'typeless prim'}; expected a collider Mesh")
        return
    purpose = UsdGeom.Imageable(prim).GetPurposeAttr().Get()
    if purpose != UsdGeom.Tokens.guide:
        emit(element + ".purpose", f"is {purpose!r}; expected 'guide' (never drawn)")
    for api in (UsdPhysics.CollisionAPI, UsdPhysics.MeshCollisionAPI):
        if not prim.HasAPI(api):
            emit(element, f"has no UsdPhysics {api.__name__}; expected it applied")
    approximation = UsdPhysics.MeshCollisionAPI(prim).GetApproximationAttr().Get()
    if prim.HasAPI(UsdPhysics.MeshCollisionAPI) and approximation not in APPROXIMATION.values():
        emit(
            element + ".physics:approximation",
            f"is {approximation!r}; expected one of {sorted(APPROXIMATION.values())}",
        )
    if prim.GetParent().GetName() != COLLIDERS:
        emit(element, f"is not in a {COLLIDERS!r} scope under the mesh's asset")


def check_layout(stage, emit: Emit) -> None:
    """The target's promises (layer customLayerData 'target'), and the model hierarchy:
    LOD layout, instancing style, colliders' schemas, contiguous kinds."""
    from pxr import Usd, UsdGeom

    emit = once(emit)  # prims outside the variant sets repeat for every selection
    promise = promised(stage)
    layout = LOD_LAYOUTS.get(promise.get("usd_lods", ""))
    for prim, set_name in lod_prims(stage):
        if layout is not None and set_name != layout.variant_set:
            emit(
                str(prim.GetPath()),
                f"has a variant set '{set_name}'; target {promise.get('name')!r} promises "
                f"usd_lods {promise['usd_lods']!r}, the set '{layout.variant_set}'",
            )
            continue
        _check_lod_prim(stage, prim, set_name, emit)
    style = promise.get("usd_instancing")
    for selection in _selections(stage):
        for prim in stage.Traverse():
            element = _where(str(prim.GetPath()), selection)
            if prim.IsA(UsdGeom.PointInstancer) and style == "instanceable":
                emit(element, "is a PointInstancer; target promises instanceable references")
            elif instance_group(prim):
                if style == "point_instancer":
                    emit(element, "is a group of references; target promises a PointInstancer")
                for child in prim.GetChildren():
                    if not child.IsInstance():
                        emit(
                            _where(str(child.GetPath()), selection),
                            "is not an instance; expected an instanceable reference",
                        )
            if role_of(prim) == Role.COLLIDER and prim.IsA(UsdGeom.Mesh):
                _check_collider(prim, element, emit)
            model = Usd.ModelAPI(prim)
            kind = model.GetKind()
            if kind in ("component", "group", "assembly") and not prim.GetParent().IsPseudoRoot():
                parent = Usd.ModelAPI(prim.GetParent()).GetKind()
                if parent not in MODEL_PARENTS:
                    emit(
                        element,
                        f"has kind {kind!r} under a prim of kind {parent!r}; expected "
                        f"a group or assembly above every model (USD's model hierarchy)",
                    )


def _faces(mesh) -> int:
    return len(_array(mesh.GetFaceVertexCountsAttr().Get()))


def check_counts(stage, manifest: dict, emit: Emit) -> None:
    """The main layer against the manifest: the planet's faces per LOD (``lods[i].faces``;
    not vertices, which count the glTF soup's corners where USD stores welded points)
    and each instancer's instances."""
    from pxr import Usd, UsdGeom

    root = stage.GetDefaultPrim()
    if not root:
        return
    planet = next((p for p in root.GetChildren() if role_of(p) == Role.PLANET), None)
    lods = manifest.get("lods")
    if planet is not None and isinstance(lods, list):
        sets = [n for n in LOD_SETS if planet.GetVariantSets().HasVariantSet(n)]
        faces = []
        for i in range(len(lods)):
            if sets:
                with Usd.EditContext(stage, stage.GetSessionLayer()):
                    planet.GetVariantSets().GetVariantSet(sets[0]).SetVariantSelection(f"LOD{i}")
            meshes = [
                p
                for p in Usd.PrimRange(planet)
                if p.IsA(UsdGeom.Mesh) and role_of(p) == Role.PLANET
            ]
            faces.append(_faces(UsdGeom.Mesh(meshes[0])) if meshes else None)
        if sets:
            with Usd.EditContext(stage, stage.GetSessionLayer()):
                planet.GetVariantSets().GetVariantSet(sets[0]).ClearVariantSelection()
        for i, (entry, actual) in enumerate(zip(lods, faces, strict=True)):
            if isinstance(entry, dict) and entry.get("faces") != actual:
                emit(
                    f"{planet.GetPath()} LOD{i}",
                    f"has {actual} faces, the manifest {entry.get('faces')}",
                )
    for entry in manifest.get("instancers") or []:
        if not isinstance(entry, dict):
            continue
        prim = root.GetChild(str(entry.get("name", "")))
        if not prim:
            emit(f"{root.GetPath()}/{entry.get('name')}", "is in the manifest, not in the stage")
            continue
        if prim.IsA(UsdGeom.PointInstancer):
            count = len(_array(UsdGeom.PointInstancer(prim).GetProtoIndicesAttr().Get()))
        else:
            count = len(prim.GetChildren())
        if count != entry.get("instances"):
            emit(
                str(prim.GetPath()),
                f"holds {count} instances, the manifest {entry.get('instances')}",
            )


def _corner_values(mesh, name: str, corners: int) -> np.ndarray | None:
    """The primvar ``name`` of ``mesh`` per face corner, in faceVertexIndices order
    (faceVarying flattened; vertex through the indices), or None."""
    from pxr import UsdGeom

    primvar = UsdGeom.PrimvarsAPI(mesh).GetPrimvar(name)
    if not primvar or not primvar.HasAuthoredValue():
        return None
    values = _array(primvar.ComputeFlattened()).astype(np.float64).reshape(-1)
    if primvar.GetInterpolation() == UsdGeom.Tokens.vertex:
        idx = _array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1)
        values = values[idx]
    return values if len(values) == corners else None


def recorded_shape(stage) -> tuple[float, float, float, bool] | None:
    """``geometry.planet_shape`` of the preset the root layer records (its
    customLayerData ``metadata``, JSON); None without one."""
    text = stage.GetRootLayer().customLayerData.get("metadata")
    if not isinstance(text, str):
        return None
    try:
        meta = json.loads(text)
    except (ValueError, RecursionError):  # damaged, or nested past the parser's depth
        return None
    return geo.planet_shape(meta.get("preset") if isinstance(meta, dict) else None)


def check_water(stage, emit: Emit, scene: bool = True) -> None:
    """The rivers and lakes of the stage (by role) as check/water.py holds them in
    glTF: rivers descend (their ``flow`` primvar gives the direction) to the sea or a
    lake, lakes are flat inside their basins, nothing on the ground stands in them;
    and every ``biome`` primvar value is one of its customData names. ``scene``: the
    bake's main layer (an asset layer of rivers alone has no planet to hold them)."""
    from pxr import UsdGeom

    from .water import Ground, Soup, check_biome_values, check_clear, check_lakes, check_rivers

    emit = once(emit)
    planet = None
    sea: float | None = None
    rivers: dict[str, Soup] = {}
    lakes: dict[str, Soup] = {}
    placed: dict[str, np.ndarray] = {}
    for selection in _selections(stage):
        lod0 = all(v == "LOD0" for _, v in selection.values())
        for prim in stage.Traverse():
            element = _where(str(prim.GetPath()), selection)
            role = role_of(prim)
            parts = str(prim.GetPath()).split("/")
            name = parts[2] if len(parts) > 2 else prim.GetName()  # the component's
            if prim.IsA(UsdGeom.Mesh):
                mesh = UsdGeom.Mesh(prim)
                pts = _array(mesh.GetPointsAttr().Get())
                idx = _array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1)
                if not len(pts) or len(idx) % 3 or (len(idx) and idx.max() >= len(pts)):
                    continue  # usd.geometry says why
                biome = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("biome")
                if biome and biome.HasAuthoredValue() and lod0:
                    names = biome.GetAttr().GetCustomDataByKey("biomes")
                    names = list(names) if names is not None else None
                    check_biome_values(
                        name, element + ".primvars:biome", _array(biome.Get()), names, emit
                    )
                corners = _world_points(prim, pts)[idx].reshape(-1, 3, 3)
                if role == Role.PLANET and planet is None and lod0:
                    planet = corners
                elif role == Role.OCEAN and sea is None:
                    # the finite points' radius: a broken point is usd.geometry's finding,
                    # not every river's
                    radii = geo.radii(_world_points(prim, pts))
                    radii = radii[np.isfinite(radii)]
                    sea = float(np.median(radii)) if len(radii) else None
                elif role == Role.RIVER and element not in rivers:
                    flow = _corner_values(mesh, "flow", len(idx))
                    rivers[element] = Soup(
                        name, element, corners, None if flow is None else flow.reshape(-1, 3)
                    )
                elif role == Role.LAKE and element not in lakes:
                    lakes[element] = Soup(name, element, corners)
            elif role == Role.GROUND and element not in placed:
                if prim.IsA(UsdGeom.PointInstancer):
                    inst = UsdGeom.PointInstancer(prim)
                    positions = _array(inst.GetPositionsAttr().Get())
                    if len(positions) and np.isfinite(positions).all():
                        placed[element] = _world_points(prim, positions)
                elif instance_group(prim):
                    world = _instance_positions(prim, element, lambda *_: None)
                    if world is not None:
                        placed[element] = world
    if not rivers and not lakes:
        return
    if planet is None:
        if scene:
            emit("/", "has rivers or lakes but no planet at LOD0 to hold them")
        return
    shape = recorded_shape(stage)  # the sea level even where the ocean is off
    radius = shape[0] if shape else float(np.nanmax(geo.radii(planet.reshape(-1, 3))))
    ground = Ground(planet, shape[2] if shape else sea, radius)
    for soup in rivers.values():
        check_rivers(soup, list(lakes.values()), ground, emit)
    for soup in lakes.values():
        check_lakes(soup, ground, emit)
    water = [*rivers.values(), *lakes.values()]
    check_clear(
        [(element, element + ".positions", world) for element, world in placed.items()],
        water,
        emit,
    )


def check_usd(folder: Path, rel: str, manifest: dict | None = None) -> list[CheckRun]:
    """Every check of the USD layer ``folder / rel`` (opened as a stage of its own);
    ``manifest`` (the bake's, for its main layer) adds the count checks."""
    holder: dict = {}

    def opening(emit: Emit) -> None:
        holder["stage"] = _open(folder / rel, emit, folder)

    runs = [run_check("usd.open", rel, opening)]
    stage = holder.get("stage")
    if stage is None:
        return runs
    runs.append(run_check("usd.validators", rel, lambda e: check_validators(stage, e)))
    runs.append(run_check("usd.geometry", rel, lambda e: check_geometry(stage, e)))
    runs.append(run_check("usd.layout", rel, lambda e: check_layout(stage, e)))
    runs.append(run_check("usd.water", rel, lambda e: check_water(stage, e, manifest is not None)))
    if manifest is not None:
        runs.append(run_check("usd.counts", rel, lambda e: check_counts(stage, manifest, e)))
    return runs
