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

pxr is imported inside the functions. Elements are prim paths, with the
variant selection in braces where one was made, for example
``/earthlike/planet{lod=LOD2}/Geom/mesh``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..guarded import LIMITS, UnsafeInputError, check_file
from ..scene import Role
from . import geometry as geo
from .report import CheckRun
from .runner import Emit, fmt_point, once, run_check

LOD_SET = "lod"
ROLE_KEY = "planetbake:role"  # writers/usd.py's customData key
USD_LAYERS = (".usd", ".usda", ".usdc", ".usdz")
# Validator error types that fail the check (Info does not).
FAILING = ("Error", "Warn")
INSTANCER_ROLES = (Role.GROUND, Role.AIRBORNE, Role.RING)
# A ground instance may sit this fraction of the planet's radius off the LOD0 surface.
SURFACE_TOLERANCE = 0.05
SEA_TOLERANCE = 1e-5  # relative: float32 rounding of the ocean's radius


def _selections(stage):
    """Yield a label for every LOD variant, selecting it in the session layer first
    ('' for the stage as authored, when no prim has a 'lod' variant set)."""
    from pxr import Usd

    prims = [p for p in stage.Traverse() if p.GetVariantSets().HasVariantSet(LOD_SET)]
    if not prims:
        yield {}
        return
    for prim in prims:
        vset = prim.GetVariantSets().GetVariantSet(LOD_SET)
        for name in vset.GetVariantNames():
            with Usd.EditContext(stage, stage.GetSessionLayer()):
                vset.SetVariantSelection(name)
            yield {str(prim.GetPath()): name}
        with Usd.EditContext(stage, stage.GetSessionLayer()):
            vset.ClearVariantSelection()


def _where(path: str, selection: dict[str, str]) -> str:
    for prim, name in selection.items():
        if path == prim or path.startswith(prim + "/"):
            return f"{prim}{{{LOD_SET}={name}}}{path[len(prim) :]}"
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
    """Every validator usd-core ships, on every LOD variant."""
    from pxr import UsdValidation

    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    context = UsdValidation.ValidationContext(validators)
    emit = once(emit)  # an error outside the variant sets repeats for every selection
    for selection in _selections(stage):
        for error in context.Validate(stage):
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
        if primvar.IsIndexed():
            continue
        n = len(_array(primvar.Get()))
        want = _expected_count(primvar.GetInterpolation(), len(points), faces, corners)
        if want >= 0 and n != want:
            emit(
                f"{element}.{primvar.GetPrimvarName()}",
                f"{n} values for interpolation '{primvar.GetInterpolation()}'; expected {want}",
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
                lod0 = all(v == "LOD0" for v in selection.values())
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
    if planet is None or not placed:
        return
    verts, faces = geo.weld(planet.astype(np.float32))
    scale = float(np.nanmax(geo.radii(verts)))
    for element, (role, world) in placed.items():
        surface = geo.surface_radius(verts, faces, world)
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


def check_usd(folder: Path, rel: str) -> list[CheckRun]:
    """Every check of the USD layer ``folder / rel`` (opened as a stage of its own)."""
    holder: dict = {}

    def opening(emit: Emit) -> None:
        holder["stage"] = _open(folder / rel, emit, folder)

    runs = [run_check("usd.open", rel, opening)]
    stage = holder.get("stage")
    if stage is None:
        return runs
    runs.append(run_check("usd.validators", rel, lambda e: check_validators(stage, e)))
    runs.append(run_check("usd.geometry", rel, lambda e: check_geometry(stage, e)))
    return runs
