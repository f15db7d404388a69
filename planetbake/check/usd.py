"""Checks of USD layers: opening and composing, every usd-core validator on every
LOD variant, and the geometry the validators do not look at (finite points,
indices in range, primvar counts against their interpolation, extents, bound
materials, PointInstancer arrays, instances on the planet's surface).

pxr is imported inside the functions. Elements are prim paths, with the
variant selection in braces where one was made, for example
``/earthlike/planet{lod=LOD2}/Geom/mesh``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import geometry as geo
from .report import CheckRun
from .runner import Emit, fmt_point, once, run_check

LOD_SET = "lod"
# Validator error types that fail the check (Info does not).
FAILING = ("Error", "Warn")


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


def _open(path: Path, emit: Emit):
    from pxr import Tf, Usd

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
                path = str(sites[0].GetProperty().GetPath() if sites[0].IsProperty()
                           else prim.GetPath())  # fmt: skip
            emit(_where(path, selection), f"{error.GetName()}: {error.GetMessage()}")


def _array(value) -> np.ndarray:
    return np.asarray(value) if value is not None else np.zeros((0,))


def _expected_count(interpolation: str, points: int, faces: int, corners: int) -> int:
    return {"constant": 1, "uniform": faces, "vertex": points, "varying": points,
            "faceVarying": corners}.get(interpolation, -1)  # fmt: skip


def _check_mesh(mesh, element: str, emit: Emit) -> None:
    from pxr import UsdGeom, UsdShade

    points = _array(mesh.GetPointsAttr().Get())
    counts = _array(mesh.GetFaceVertexCountsAttr().Get())
    indices = _array(mesh.GetFaceVertexIndicesAttr().Get())
    if points.size and not np.isfinite(points).all():
        bad = geo.non_finite_rows(points.reshape(len(points), -1))
        emit(element + ".points", f"{len(bad)} points are NaN or infinite, first point {bad[0]} "
             f"= {fmt_point(points[bad[0]])}; expected finite numbers")  # fmt: skip
    if counts.sum() != len(indices):
        emit(element + ".faceVertexCounts", f"sum to {int(counts.sum())}, but there are "
             f"{len(indices)} faceVertexIndices")  # fmt: skip
    if len(indices) and (indices.min() < 0 or indices.max() >= len(points)):
        emit(element + ".faceVertexIndices", f"an index is outside the {len(points)} points")
    faces, corners = len(counts), len(indices)
    normals = mesh.GetNormalsAttr()
    if normals.HasAuthoredValue():
        n = len(_array(normals.Get()))
        want = _expected_count(mesh.GetNormalsInterpolation(), len(points), faces, corners)
        if n != want:
            emit(element + ".normals", f"{n} normals for interpolation "
                 f"'{mesh.GetNormalsInterpolation()}'; expected {want}")  # fmt: skip
    for primvar in UsdGeom.PrimvarsAPI(mesh).GetPrimvarsWithAuthoredValues():
        if primvar.IsIndexed():
            continue
        n = len(_array(primvar.Get()))
        want = _expected_count(primvar.GetInterpolation(), len(points), faces, corners)
        if want >= 0 and n != want:
            emit(f"{element}.{primvar.GetPrimvarName()}", f"{n} values for interpolation "
                 f"'{primvar.GetInterpolation()}'; expected {want}")  # fmt: skip
    extent = _array(mesh.GetExtentAttr().Get())
    if points.size and np.isfinite(points).all():
        want = np.array([points.min(axis=0), points.max(axis=0)])
        if extent.shape != (2, 3) or not np.array_equal(extent, want):
            emit(element + ".extent", f"is {extent.tolist()}, the points give {want.tolist()}")
    binding = UsdShade.MaterialBindingAPI(mesh.GetPrim())
    if mesh.GetPrim().HasRelationship("material:binding"):
        material, _ = binding.ComputeBoundMaterial()
        if not material:
            targets = mesh.GetPrim().GetRelationship("material:binding").GetTargets()
            emit(element + ".material:binding", f"targets {[str(t) for t in targets]}, which "
                 "is not a Material; expected the binding to resolve")  # fmt: skip


def _check_instancer(inst, element: str, emit: Emit) -> np.ndarray | None:
    """Array consistency of a PointInstancer; its positions (k, 3) in world space."""
    from pxr import Usd, UsdGeom

    targets = inst.GetPrototypesRel().GetTargets()
    stage = inst.GetPrim().GetStage()
    for t in targets:
        if not stage.GetPrimAtPath(t):
            emit(element + ".prototypes", f"target {t} does not exist")
    proto = _array(inst.GetProtoIndicesAttr().Get())
    positions = _array(inst.GetPositionsAttr().Get())
    if len(proto) and (proto.min() < 0 or proto.max() >= len(targets)):
        emit(element + ".protoIndices", f"an index is outside the {len(targets)} prototypes")
    for name, attr in (("positions", inst.GetPositionsAttr()),
                       ("orientations", inst.GetOrientationsAttr()),
                       ("scales", inst.GetScalesAttr())):  # fmt: skip
        if attr.HasAuthoredValue():
            n = len(_array(attr.Get()))
            if n != len(proto):
                emit(f"{element}.{name}", f"{n} values for {len(proto)} protoIndices")
    if not len(positions) or not np.isfinite(positions).all():
        if len(positions):
            emit(element + ".positions", "holds NaN or infinity; expected finite numbers")
        return None
    xf = UsdGeom.XformCache(Usd.TimeCode.Default()).GetLocalToWorldTransform(inst.GetPrim())
    m = np.array(xf, dtype=np.float64).T  # Gf matrices are row-vector
    return positions.astype(np.float64) @ m[:3, :3].T + m[:3, 3]


def check_geometry(stage, emit: Emit) -> None:
    """Meshes and PointInstancers on every LOD variant; instances on the planet's LOD0."""
    from pxr import Usd, UsdGeom

    emit = once(emit)  # prims outside the variant sets repeat for every selection
    planet = None
    placed: dict[str, np.ndarray] = {}
    for selection in _selections(stage):
        for prim in stage.Traverse():
            element = _where(str(prim.GetPath()), selection)
            if prim.IsA(UsdGeom.Mesh):
                mesh = UsdGeom.Mesh(prim)
                _check_mesh(mesh, element, emit)
                lod0 = all(v == "LOD0" for v in selection.values())
                if planet is None and lod0 and "/planet" in str(prim.GetPath()).lower():
                    xf = UsdGeom.XformCache(Usd.TimeCode.Default()).GetLocalToWorldTransform(prim)
                    m = np.array(xf, dtype=np.float64).T
                    pts = _array(mesh.GetPointsAttr().Get()).astype(np.float64)
                    idx = _array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
                    planet = (pts @ m[:3, :3].T + m[:3, 3])[idx]
            elif prim.IsA(UsdGeom.PointInstancer):
                world = _check_instancer(UsdGeom.PointInstancer(prim), element, emit)
                if world is not None and not any(w in element.lower() for w in ("cloud", "ring")):
                    placed.setdefault(element, world)
    if planet is None or not placed:
        return
    verts, faces = geo.weld(planet.astype(np.float32))
    scale = float(np.nanmax(geo.radii(verts)))
    for element, world in placed.items():
        surface = geo.surface_radius(verts, faces, world)
        above = geo.radii(world) - surface
        bad = np.flatnonzero(np.isfinite(above) & (np.abs(above) > 0.05 * scale))
        if len(bad):
            i = bad[0]
            emit(element + ".positions", f"{len(bad)} of {len(world)} instances are off the "
                 f"planet's surface, first instance {i} {above[i]:+.4g} from it; expected on "
                 "the LOD0 surface")  # fmt: skip


def check_usd(folder: Path, rel: str) -> list[CheckRun]:
    """Every check of the USD layer ``folder / rel`` (opened as a stage of its own)."""
    holder: dict = {}

    def opening(emit: Emit) -> None:
        holder["stage"] = _open(folder / rel, emit)

    runs = [run_check("usd.open", rel, opening)]
    stage = holder.get("stage")
    if stage is None:
        return runs
    runs.append(run_check("usd.validators", rel, lambda e: check_validators(stage, e)))
    runs.append(run_check("usd.geometry", rel, lambda e: check_geometry(stage, e)))
    return runs
