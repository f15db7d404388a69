"""USD per bake target: Unreal's LOD variant sets, Unity's instanceable references,
colliders with UsdPhysics, a contiguous model hierarchy, welded points and indexed
primvars; every variant clean under all of usd-core's validators, bytes stable."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdPhysics, UsdShade, UsdValidation

from planetbake.check import check_folder
from planetbake.check.usd import check_usd
from planetbake.geometry.mesh import make_mesh, unique_rows
from planetbake.pipeline import bake
from planetbake.preset import Preset, builtin_names, builtin_path, load_preset
from planetbake.preset.loader import with_overrides
from planetbake.scene import Collider, Role, Scene
from planetbake.targets import TARGETS
from planetbake.targets.colliders import naming
from planetbake.writers import write
from planetbake.writers.usd import indexed, instance_names
from tests.helpers import USD_RUNS, cube, planet_scene, run_cli, sphere

# Bakes through the CLI or in fresh processes, seconds each: the bake stage (pytest -m bake).
pytestmark = pytest.mark.bake

PRESETS = ["default", *builtin_names()]
# The targets that write USD (web and godot import none).
USD_TARGETS = [n for n, t in TARGETS.items() if any(f.startswith("usd") for f in t.allowed_formats)]
MODEL_KINDS = ("component", "group", "assembly")
# Unreal's LOD<N> variant and prim names (UsdGeomMeshImpl::GetLODIndexFromName).
UNREAL_LOD_NAME = re.compile(r"LOD(\d+)")


@pytest.fixture(scope="module")
def scenes() -> dict[str, Scene]:
    """Each preset baked once and written for every target (``written``). Baked for
    Unreal, whose colliders are convex pieces: every naming takes those, while
    Unreal's UCX_ naming refuses the generic target's simplified planet."""
    out = {}
    for name in PRESETS:
        preset = Preset() if name == "default" else load_preset(builtin_path(name))
        out[name] = bake(with_overrides(preset, lod=3, target="unreal"))
    return out


def save(files: dict[str, bytes], folder: Path) -> Path:
    for name, data in files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(data)
    (main,) = [name for name in files if "/" not in name]
    return folder / main


def written(scene: Scene, target: str, folder: Path, fmt: str = "usdc") -> Path:
    return save(write(fmt, scene.with_target(TARGETS[target]), "planet"), folder)


def validation_errors(stage: Usd.Stage, what=None) -> list[str]:
    """Every issue of all of usd-core's validators on ``what`` (default: ``stage``; or a
    Usd.PrimRange) at the current variant selection."""
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    issues = UsdValidation.ValidationContext(validators).Validate(stage if what is None else what)
    return [f"{e.GetType().displayName} {e.GetName()}: {e.GetMessage()}" for e in issues]


def every_variant(stage: Usd.Stage):
    """Yield (prim path, set, variant) for every LOD variant of every prim (selected in the
    session layer, the others at their default), or one (None, None, None). Instances
    are left out: their asset layer's own stage shows each of its variants."""
    sets = [
        (p.GetPath(), name)
        for p in stage.Traverse()
        if not p.IsInstance()
        for name in p.GetVariantSets().GetNames()
    ]
    for path, set_name in sets:
        vset = stage.GetPrimAtPath(path).GetVariantSets().GetVariantSet(set_name)
        for name in vset.GetVariantNames():
            with Usd.EditContext(stage, stage.GetSessionLayer()):
                vset.SetVariantSelection(name)
            yield str(path), set_name, name
        with Usd.EditContext(stage, stage.GetSessionLayer()):
            vset.ClearVariantSelection()
    if not sets:
        yield None, None, None


def model_hierarchy_problems(stage: Usd.Stage) -> list[str]:
    """USD's rule: a prim of a model kind has only group / assembly ancestors, and nothing
    below a component is a model; instance proxies (Unity's instances) included."""
    out = []
    for prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies()):
        kind = Usd.ModelAPI(prim).GetKind()
        if kind not in MODEL_KINDS:
            continue
        ancestors = []
        parent = prim.GetParent()
        while not parent.IsPseudoRoot():
            ancestors.append(Usd.ModelAPI(parent).GetKind())
            parent = parent.GetParent()
        if any(k not in ("group", "assembly") for k in ancestors):
            out.append(f"{prim.GetPath()} ({kind}) under kinds {ancestors}")
        if not prim.IsModel():
            out.append(f"{prim.GetPath()} ({kind}) is not a model for USD")
    return out


@pytest.mark.parametrize("target", USD_TARGETS)
@pytest.mark.parametrize("name", PRESETS)
def test_every_variant_is_clean_and_kinds_are_contiguous(scenes, tmp_path, name, target) -> None:
    main = written(scenes[name], target, tmp_path)
    for layer in sorted((tmp_path / "assets").glob("*.usdc")):
        stage = Usd.Stage.Open(str(layer))
        assert model_hierarchy_problems(stage) == [], layer.name  # kinds sit outside variants
        for where in every_variant(stage):
            assert validation_errors(stage) == [], (layer.name, where)
    # The main layer: all of it as authored (instance proxies included), then each variant
    # of the prims that hold one, their subtree (Unity's thousands of instances stay put).
    stage = Usd.Stage.Open(str(main))
    assert validation_errors(stage) == []
    assert model_hierarchy_problems(stage) == []
    for where in every_variant(stage):
        subtree = Usd.PrimRange(stage.GetPrimAtPath(where[0])) if where[0] else stage
        assert validation_errors(stage, subtree) == [], where
    kinds = [Usd.ModelAPI(p).GetKind() for p in Usd.PrimRange.Stage(stage)]
    assert kinds.count("assembly") == 1 and "component" in kinds
    if scenes[name].instancers:
        assert "group" in kinds


# --- Unreal: the 'LOD' variant set ----------------------------------------------


def unreal_lod_meshes(prim: Usd.Prim) -> list[tuple[int, Sdf.Path]]:
    """What Unreal's USD importer combines into one StaticMesh (UsdUtils::IterateLODMeshes):
    on a prim with a variant set named exactly 'LOD', for every variant named LOD<N>,
    the prim's Mesh child named like the variant. Another Mesh child is the importer's
    warning ("each LOD variant should contain only a single Mesh prim named the same as
    the variant"): it fails here. Returns (N, mesh path) in N order (prim handles
    expire when the selection changes)."""
    stage = prim.GetStage()
    assert prim.GetVariantSets().HasVariantSet("LOD")
    vset = prim.GetVariantSets().GetVariantSet("LOD")
    assert UNREAL_LOD_NAME.fullmatch(vset.GetVariantSelection())  # DoesPrimContainMeshLODs
    out = []
    for name in vset.GetVariantNames():
        match = UNREAL_LOD_NAME.fullmatch(name)
        assert match, name
        with Usd.EditContext(stage, stage.GetSessionLayer()):
            vset.SetVariantSelection(name)
        meshes = [c for c in prim.GetChildren() if c.IsA(UsdGeom.Mesh)]
        assert [m.GetName() for m in meshes] == [name]
        out.append((int(match[1]), meshes[0].GetPath()))
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        vset.ClearVariantSelection()
    return sorted(out, key=lambda t: t[0])


@pytest.mark.parametrize("name", ["default", "earthlike"])
def test_unreal_lod_variant_sets_follow_the_importer_rule(scenes, tmp_path, name) -> None:
    scene = scenes[name]
    main = written(scene, "unreal", tmp_path)
    nodes = [*scene.nodes, *scene.prototypes()]
    chained = [n for n in nodes if len(n.chain) > 1]
    assert any(n.role == Role.PLANET for n in chained) and len(chained) > 1
    for node in nodes:
        layer = tmp_path / "assets" / f"planet_{node.name}.usdc"
        stage = Usd.Stage.Open(str(layer))
        root = stage.GetDefaultPrim()
        if len(node.chain) == 1:
            assert root.GetVariantSets().GetNames() == []
            assert [c.GetName() for c in root.GetChildren() if c.IsA(UsdGeom.Mesh)] == ["LOD0"]
            continue
        assert root.GetVariantSets().GetNames() == ["LOD"]  # exactly the name, nothing else
        vset = root.GetVariantSets().GetVariantSet("LOD")
        assert vset.GetVariantSelection() == "LOD0"
        lods = unreal_lod_meshes(root)
        assert [i for i, _ in lods] == list(range(len(node.chain)))
        for (i, mesh), want in zip(lods, node.chain, strict=True):
            with Usd.EditContext(stage, stage.GetSessionLayer()):
                vset.SetVariantSelection(f"LOD{i}")
            assert mesh == root.GetPath().AppendChild(f"LOD{i}")
            geom = UsdGeom.Mesh(stage.GetPrimAtPath(mesh))
            assert len(geom.GetFaceVertexCountsAttr().Get()) == want.face_count
            bound, _ = UsdShade.MaterialBindingAPI(geom.GetPrim()).ComputeBoundMaterial()
            material = scene.materials[node.material].name
            assert bound and bound.GetPath() == root.GetPath().AppendPath(f"Materials/{material}")
            assert validation_errors(stage) == [], (node.name, i)
        with Usd.EditContext(stage, stage.GetSessionLayer()):
            vset.ClearVariantSelection()
    # Through the main layer the planet keeps the rule (the reference brings the set).
    stage = Usd.Stage.Open(str(main))
    planet = stage.GetDefaultPrim().GetChild("planet")
    assert len(unreal_lod_meshes(planet)) == len(scene.node("planet").chain)


def test_an_extra_mesh_in_a_lod_variant_is_a_finding(tmp_path) -> None:
    written(planet_scene(), "unreal", tmp_path)
    layer = Sdf.Layer.FindOrOpen(str(tmp_path / "assets" / "planet_planet.usdc"))
    variant = layer.GetPrimAtPath("/planet{LOD=LOD1}")
    Sdf.PrimSpec(variant, "extra", Sdf.SpecifierDef, "Mesh")
    layer.Save()
    runs = {r.check: r for r in check_usd(tmp_path, "assets/planet_planet.usdc")}
    assert [f"{f.element}: {f.message}" for f in runs["usd.layout"].findings] == [
        "/planet{LOD=LOD1}: holds meshes ['/planet/LOD1', '/planet/extra']; expected one, "
        "/planet/LOD1",
        "/planet{LOD=LOD1}: has Mesh children ['LOD1', 'extra']; expected exactly ['LOD1']",
    ]


def test_a_layout_other_than_the_promised_one_is_a_finding(tmp_path) -> None:
    written(planet_scene(), "unreal", tmp_path)
    layer = Sdf.Layer.FindOrOpen(str(tmp_path / "assets" / "planet_planet.usdc"))
    data = dict(layer.customLayerData)
    data["target"] = {**data["target"], "usd_lods": "lod"}
    layer.customLayerData = data
    layer.Save()
    runs = {r.check: r for r in check_usd(tmp_path, "assets/planet_planet.usdc")}
    assert [f.message for f in runs["usd.layout"].findings] == [
        "has a variant set 'LOD'; target 'unreal' promises usd_lods 'lod', the set 'lod'"
    ]


# --- Unity: instanceable references ---------------------------------------------


def _matrices(values) -> np.ndarray:
    return np.array([np.array(m, dtype=np.float64) for m in values])


def test_unity_instances_are_instanceable_references_placed_like_the_point_instancer(
    scenes, tmp_path
) -> None:
    scene = scenes["earthlike"]
    assert scene.instancers
    pi_stage = Usd.Stage.Open(str(written(scene, "generic", tmp_path / "generic")))
    unity_main = written(scene, "unity", tmp_path / "unity")
    stage = Usd.Stage.Open(str(unity_main))
    assert not [p for p in stage.Traverse() if p.IsA(UsdGeom.PointInstancer)]
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    now = Usd.TimeCode.Default()
    for inst in scene.instancers:
        pi_prim = pi_stage.GetDefaultPrim().GetChild(inst.name)
        pi = UsdGeom.PointInstancer(pi_prim)
        parent = np.array(
            UsdGeom.XformCache(now).GetLocalToWorldTransform(pi_prim), dtype=np.float64
        )
        want = _matrices(pi.ComputeInstanceTransformsAtTime(now, now)) @ parent
        group = stage.GetDefaultPrim().GetChild(inst.name)
        assert Usd.ModelAPI(group).GetKind() == "group"
        assert group.GetCustomDataByKey("planetbake:role") == inst.role
        children = list(group.GetChildren())
        assert [c.GetName() for c in children] == instance_names(inst)
        got = _matrices(cache.GetLocalToWorldTransform(c) for c in children)
        assert got.shape == want.shape == (inst.count, 4, 4)
        # Translations are the same float32 numbers; rotation-scale differs only by the
        # PointInstancer's half-precision orientations (Unity's get full floats).
        assert np.array_equal(got[:, 3, :3], want[:, 3, :3])
        size = np.abs(inst.scales).max()
        assert np.allclose(got[:, :3, :3], want[:, :3, :3], atol=2e-3 * size, rtol=0)
        targets = pi.GetPrototypesRel().GetTargets()
        proto_refs = [
            pi_stage.GetPrimAtPath(t).GetPrimStack()[0].referenceList.prependedItems[0]
            for t in targets
        ]
        for child, k in zip(children, inst.proto_indices.tolist(), strict=True):
            assert child.IsInstance() and child.IsInstanceable()
            refs = child.GetPrimStack()[0].referenceList.prependedItems
            assert list(refs) == [proto_refs[k]]
            orient = UsdGeom.Xformable(child).GetOrderedXformOps()[1]
            assert orient.GetOpType() == UsdGeom.XformOp.TypeOrient
            assert orient.GetPrecision() == UsdGeom.XformOp.PrecisionFloat
        q = [UsdGeom.Xformable(c).GetOrderedXformOps()[1].Get() for c in children]
        xyzw = np.array([[*v.GetImaginary(), v.GetReal()] for v in q], dtype=np.float32)
        assert np.array_equal(xyzw, inst.rotations)


# --- colliders ------------------------------------------------------------------


def _collider_scene(target: str = "generic") -> Scene:
    """A planet collider (convex when the target's engine takes convex pieces only) and
    a prototype's two convex pieces."""
    scene = planet_scene()
    box = cube(0.05)
    shifted = make_mesh(box.positions + np.float32(0.01), box.normals, indices=box.indices)
    convex_only = naming(TARGETS[target].colliders).convex_only
    colliders = (
        Collider("planet", (sphere(1),), convex=convex_only, tolerance=0.01),
        Collider("stone_a", (box, shifted), convex=True, tolerance=0.002),
    )
    return replace(scene, colliders=colliders)


@pytest.mark.parametrize("target", USD_TARGETS)
def test_colliders_are_guide_meshes_with_physics_schemas(tmp_path, target) -> None:
    scene = _collider_scene(target)
    main = written(scene, target, tmp_path)
    scheme = naming(TARGETS[target].colliders)
    expected = {
        "planet": ("convexHull" if scheme.convex_only else "none", [sphere(1)]),
        "stone_a": ("convexHull", [c for c in scene.colliders[1].pieces]),
    }
    for owner, (approximation, pieces) in expected.items():
        stage = Usd.Stage.Open(str(tmp_path / "assets" / f"planet_{owner}.usdc"))
        root = stage.GetDefaultPrim()
        scope = root.GetChild("Colliders")
        assert scope.IsA(UsdGeom.Scope)
        prims = list(scope.GetChildren())
        convex = approximation == "convexHull"
        names = [scheme.name(owner, i, len(pieces), convex) for i in range(len(pieces))]
        assert [p.GetName() for p in prims] == names  # the target's naming
        for prim, piece in zip(prims, pieces, strict=True):
            geom = UsdGeom.Mesh(prim)
            assert geom.GetPurposeAttr().Get() == "guide"
            assert prim.HasAPI(UsdPhysics.CollisionAPI) and prim.HasAPI(UsdPhysics.MeshCollisionAPI)
            assert UsdPhysics.MeshCollisionAPI(prim).GetApproximationAttr().Get() == approximation
            assert prim.GetCustomDataByKey("planetbake:role") == "collider"
            points = np.asarray(geom.GetPointsAttr().Get())
            indices = np.asarray(geom.GetFaceVertexIndicesAttr().Get())
            assert np.array_equal(points[indices], piece.positions[piece.indices.ravel()])
            assert not prim.HasRelationship("material:binding")
        # Unreal: colliders never sit beside the LOD meshes (its importer would warn).
        assert [c.GetName() for c in root.GetChildren() if c.IsA(UsdGeom.Mesh)] in (
            [],
            ["LOD0"],
        )
        for where in every_variant(stage):
            assert validation_errors(stage) == [], (owner, where)
    # In the scene, the prototype's colliders travel with it under the instancer.
    stage = Usd.Stage.Open(str(main))
    colliders = [
        str(p.GetPath())
        for p in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies())
        if p.GetCustomDataByKey("planetbake:role") == "collider"
    ]
    planet_piece = scheme.name("planet", 0, 1, scheme.convex_only)
    assert f"/planet/planet/Colliders/{planet_piece}" not in colliders  # the scene root is "tiny"
    assert f"/tiny/planet/Colliders/{planet_piece}" in colliders and len(colliders) > 1
    for layer in [main, *sorted((tmp_path / "assets").glob("*.usdc"))]:
        rel = str(layer.relative_to(tmp_path))
        assert [f for r in check_usd(tmp_path, rel) for f in r.findings] == [], rel


def test_a_collider_without_its_physics_schema_is_a_finding(tmp_path) -> None:
    written(_collider_scene("unreal"), "unreal", tmp_path)
    path = tmp_path / "assets" / "planet_stone_a.usdc"
    stage = Usd.Stage.Open(str(path))
    prim = stage.GetPrimAtPath("/stone_a/Colliders/UCX_stone_a_01")
    prim.RemoveAPI(UsdPhysics.CollisionAPI)
    UsdGeom.Imageable(prim).GetPurposeAttr().Set("default")
    stage.GetRootLayer().Save()
    runs = {r.check: r for r in check_usd(tmp_path, "assets/planet_stone_a.usdc")}
    assert [f"{f.element}: {f.message}" for f in runs["usd.layout"].findings] == [
        "/stone_a/Colliders/UCX_stone_a_01.purpose: is 'default'; expected 'guide' (never drawn)",
        "/stone_a/Colliders/UCX_stone_a_01: has no UsdPhysics CollisionAPI; expected it applied",
    ]


def test_a_collider_of_no_node_is_refused() -> None:
    scene = replace(planet_scene(), colliders=(Collider("moon", (cube(),), True, 0.0),))
    with pytest.raises(ValueError, match="collider of 'moon': no such node or prototype"):
        write("usda", scene, "tiny")


# --- kinds, welded points, indexed primvars ------------------------------------


def test_a_prototype_scope_without_kind_is_a_finding(tmp_path) -> None:
    main = written(planet_scene(), "generic", tmp_path)
    layer = Sdf.Layer.FindOrOpen(str(main))
    layer.GetPrimAtPath("/tiny/rocks/Prototypes").ClearInfo("kind")
    layer.Save()
    stage = Usd.Stage.Open(str(main))
    assert model_hierarchy_problems(stage)  # the test's own rule sees it too
    runs = {r.check: r for r in check_usd(tmp_path, "planet.usdc")}
    assert [f"{f.element}: {f.message}" for f in runs["usd.layout"].findings] == [
        f"/tiny/rocks/Prototypes/{p}: has kind 'component' under a prim of kind ''; expected "
        "a group or assembly above every model (USD's model hierarchy)"
        for p in ("stone_a", "stone_b")
    ]


def test_flat_shaded_asset_points_are_welded_and_stay_faceted(scenes, tmp_path) -> None:
    scene = scenes["earthlike"]
    written(scene, "generic", tmp_path)
    soups = [p for p in scene.prototypes() if p.mesh.indices is None]
    assert len(soups) >= 3
    for proto in soups:
        stage = Usd.Stage.Open(str(tmp_path / "assets" / f"planet_{proto.name}.usdc"))
        geom = UsdGeom.Mesh(stage.GetPrimAtPath(f"/{proto.name}/Geom/mesh"))
        points = np.asarray(geom.GetPointsAttr().Get())
        indices = np.asarray(geom.GetFaceVertexIndicesAttr().Get())
        corners = proto.mesh.positions
        assert len(np.unique(points, axis=0)) == len(points) < len(corners)
        assert len(points) == len(np.unique(corners, axis=0))
        assert np.array_equal(points[indices], corners)
        # Faceted: one normal per face, the soup's own.
        assert geom.GetNormalsInterpolation() == "uniform"
        normals = np.asarray(geom.GetNormalsAttr().Get())
        assert np.array_equal(normals, proto.mesh.normals[::3])


def test_planet_colours_are_an_indexed_palette(scenes, tmp_path) -> None:
    scene = scenes["default"]
    written(scene, "generic", tmp_path)
    stage = Usd.Stage.Open(str(tmp_path / "assets" / "planet_planet.usdc"))
    geom = UsdGeom.Mesh(stage.GetPrimAtPath("/planet/Geom/mesh"))
    color = geom.GetDisplayColorPrimvar()
    mesh = scene.node("planet").mesh
    assert color.IsIndexed() and color.GetInterpolation() == "uniform"
    values = np.asarray(color.Get())
    palette = np.unique(mesh.colors, axis=0)
    assert len(values) == len(palette)
    assert len(palette) * 12 + mesh.face_count * 4 < mesh.face_count * 12  # smaller indexed
    assert len(color.GetIndices()) == mesh.face_count
    assert np.array_equal(np.asarray(color.ComputeFlattened()), mesh.colors[::3])


def test_indexed_whenever_a_value_repeats() -> None:
    few = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]], dtype=np.float32)[[0, 1, 1, 0, 1, 1]]
    distinct, indices = indexed(few)
    assert distinct.tolist() == few[[0, 1]].tolist() and indices.tolist() == [0, 1, 1, 0, 1, 1]
    assert indices.dtype == np.int32 and np.array_equal(distinct[indices], few)
    # Three rows of which two repeat: indexed too, though 2 * 12 + 3 * 4 = 36 bytes is
    # the plain 36 (the asset validator's IndexedPrimvarChecker asks it of any repeat).
    distinct, indices = indexed(few[[0, 1, 1]])
    assert len(distinct) == 2 and indices.tolist() == [0, 1, 1]
    assert indexed(np.eye(3, dtype=np.float32)) is None  # nothing repeats: plain


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_unique_rows_is_numpys_unique(k) -> None:
    # The fast path (float bits as ordered keys) against np.unique(axis=0) on what it
    # sees: palettes, negatives, repeats, and the rows it hands back to numpy
    # (-0.0 beside 0.0, NaN), every length up to a few past a vector's.
    g = np.random.default_rng(k)
    for n in (*range(1, 19), 1000, 50_000):
        palette = g.normal(size=(max(1, n // 7), k)).astype(np.float32)
        rows = palette[g.integers(0, len(palette), n)]
        rows[g.random((n, k)) < 0.05] = 0.0
        cases = [rows, np.abs(rows)]
        if n > 2:
            awkward = rows.copy()
            awkward[0, 0], awkward[1, 0] = -0.0, np.nan
            cases.append(awkward)
        for v in cases:
            want, want_inv = np.unique(v, axis=0, return_inverse=True)
            got, inv = unique_rows(v)
            assert got.dtype == np.float32 and got.tobytes() == want.tobytes(), (n, k)
            assert np.array_equal(inv, want_inv.reshape(-1)), (n, k)


# --- bytes and check ------------------------------------------------------------


@pytest.mark.parametrize("target", USD_TARGETS)
def test_bytes_identical_twice(scenes, target) -> None:
    scene = scenes["earthlike"].with_target(TARGETS[target])
    for fmt in ("usdc", "usda"):
        assert write(fmt, scene, "planet") == write(fmt, scene, "planet")


@pytest.mark.parametrize("target", USD_TARGETS)
def test_check_passes_on_each_targets_bake_and_counts_match(tmp_path, target) -> None:
    result = run_cli(
        "build", "--preset", "earthlike", "--target", target, "--lod", "3", "--format", "usdc",
        "-o", str(tmp_path), "-q",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    folder = tmp_path / "earthlike"
    report = check_folder(folder)
    assert [f"{f.file} {f.element}: {f.message}" for f in report.findings] == []
    assert any(r.check == "usd.counts" and r.file == "planet.usdc" for r in report.runs)
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["instancers"][0]["instances"] += 1
    manifest["lods"][1]["faces"] -= 1
    runs = {r.check: r for r in check_usd(folder, "planet.usdc", manifest)}
    name = manifest["instancers"][0]["name"]
    count = manifest["instancers"][0]["instances"]
    faces = manifest["lods"][1]["faces"]
    assert [f"{f.element}: {f.message}" for f in runs["usd.counts"].findings] == [
        f"/earthlike/planet LOD1: has {faces + 1} faces, the manifest {faces}",
        f"/earthlike/{name}: holds {count - 1} instances, the manifest {count}",
    ]


def test_orientation_ops_compose_as_the_point_instancer(tmp_path) -> None:
    # One instance turned a quarter about y and scaled: Unity's Xform ops and the
    # PointInstancer give the same world matrix (exactly, for a half-exact quaternion).
    scene = planet_scene()
    main = written(scene, "unity", tmp_path)
    stage = Usd.Stage.Open(str(main))
    inst = scene.instancers[0]
    child = stage.GetDefaultPrim().GetChild(inst.name).GetChildren()[1]
    m = UsdGeom.XformCache(Usd.TimeCode.Default()).GetLocalToWorldTransform(child)
    x, y, z, w = (float(v) for v in inst.rotations[1])
    want = (
        Gf.Matrix4d().SetScale(Gf.Vec3d(*(float(s) for s in inst.scales[1])))
        * Gf.Matrix4d().SetRotate(Gf.Quatd(w, x, y, z))
        * Gf.Matrix4d().SetTranslate(Gf.Vec3d(*(float(p) for p in inst.positions[1])))
    )
    assert np.allclose(np.array(m), np.array(want), atol=1e-6)


@pytest.mark.parametrize("target", USD_TARGETS)
def test_usdz_of_each_target_checks_clean(tmp_path, target) -> None:
    # One package: the layouts, instances and colliders resolve inside it too.
    scene = _collider_scene(target).with_target(TARGETS[target])
    save(write("usdz", scene, "tiny"), tmp_path)
    runs = check_usd(tmp_path, "tiny.usdz")
    assert [r.check for r in runs] == USD_RUNS
    assert [f.message for r in runs for f in r.findings] == []
    stage = Usd.Stage.Open(str(tmp_path / "tiny.usdz"))
    pieces = [
        p
        for p in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies())
        if p.GetCustomDataByKey("planetbake:role") == "collider"
    ]
    # The planet's one, and stone_a's two: once in a PointInstancer's prototypes, with
    # every instance of it among instanceable references.
    copies = int(np.count_nonzero(scene.instancers[0].proto_indices == 0))
    per_instance = TARGETS[target].usd_instancing == "instanceable"
    assert len(pieces) == 1 + 2 * (copies if per_instance else 1)
