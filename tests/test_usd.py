"""USD output: validator clean per LOD variant, read back equal to the Scene and the glb."""

from __future__ import annotations

import hashlib
import io
import os
import subprocess
import sys
import threading
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

# usd-core is a hard dependency (requirements/runtime.lock): no skip when it is missing.
from pxr import Sdf, Usd, UsdGeom, UsdShade, UsdValidation, Vt

from planetbake.check.usd import check_usd, guard, role_of
from planetbake.geometry.icosphere import counts
from planetbake.geometry.mesh import make_mesh
from planetbake.guarded import UnsafeInputError
from planetbake.materials import Material, Texture, roughness
from planetbake.pipeline import bake
from planetbake.preset import Preset, builtin_names, builtin_path, load_preset
from planetbake.preset.loader import with_overrides
from planetbake.scene import MeshNode, Role, Scene
from planetbake.writers import write
from tests.helpers import USD_RUNS, cube_scene
from tests.test_gltf import accessor, read_glb

# Bakes through the CLI or in fresh processes, seconds each: the bake stage (pytest -m bake).
pytestmark = pytest.mark.bake

ROOT = Path(__file__).resolve().parents[1]
PRESETS = ["default", *builtin_names()]
# Indexed planet meshes too (every built-in planet is a flat-shaded soup).
SMOOTH = {"planet": {"lods": [3, 2], "shading": "smooth"}, "ocean": {"shading": "flat"}}


def _preset(name: str) -> Preset:
    if name == "smooth":
        return Preset.model_validate({"name": "smooth", **SMOOTH})
    preset = Preset() if name == "default" else load_preset(builtin_path(name))
    return with_overrides(preset, lod=4)


@pytest.fixture(scope="module")
def scenes() -> dict[str, Scene]:
    return {name: bake(_preset(name)) for name in [*PRESETS, "smooth"]}


def save(files: dict[str, bytes], folder: Path) -> Path:
    """Write ``files`` below ``folder``; returns the main layer (the one at the top)."""
    for name, data in files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(data)
    (main,) = [name for name in files if "/" not in name]
    return folder / main


@pytest.fixture(scope="module")
def written(scenes, tmp_path_factory) -> dict[str, Path]:
    """Main .usdc layer of every scene, written to disk (the validators resolve files)."""
    root = tmp_path_factory.mktemp("usd")
    return {name: save(write("usdc", s, "planet"), root / name) for name, s in scenes.items()}


def validation_errors(stage: Usd.Stage) -> list[str]:
    """Every issue all of usd-core's validators report on the current variant selection."""
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    issues = UsdValidation.ValidationContext(validators).Validate(stage)
    return [f"{e.GetType().displayName} {e.GetName()}: {e.GetMessage()}" for e in issues]


def lod_selections(stage: Usd.Stage, prims=None):
    """Yield (node prim, variant name) for every LOD variant, selecting it first (in
    the session layer, so the shared main layer stays clean); a node without LODs
    is yielded once with variant None. ``prims``: default, the root's children."""
    for prim in list(stage.GetDefaultPrim().GetChildren() if prims is None else prims):
        vset = prim.GetVariantSets().GetVariantSet("lod")
        names = vset.GetVariantNames() if prim.GetVariantSets().HasVariantSet("lod") else []
        assert not names or vset.GetVariantSelection() == "LOD0"  # the default
        for name in names or [None]:
            if name is not None:
                with Usd.EditContext(stage, stage.GetSessionLayer()):
                    vset.SetVariantSelection(name)
            yield prim, name
        if names:
            with Usd.EditContext(stage, stage.GetSessionLayer()):
                vset.ClearVariantSelection()


def as_np(value) -> np.ndarray:
    return np.asarray(value)


@pytest.mark.parametrize("name", PRESETS)
def test_validators_clean_for_every_lod_variant(written, scenes, name: str) -> None:
    stage = Usd.Stage.Open(str(written[name]))
    seen = []
    for prim, variant in lod_selections(stage):
        assert validation_errors(stage) == [], (prim.GetName(), variant)
        seen.append((prim.GetName(), variant))
    planet = scenes[name].node("planet")
    assert [v for n, v in seen if n == "planet"] == [f"LOD{i}" for i in range(len(planet.chain))]
    # Every asset layer is a usable stage on its own, in every LOD variant (the
    # instancers' prototypes carry their LODs as variants in their own layers).
    layers = sorted((written[name].parent / "assets").iterdir())
    assert len(layers) == 1 + len(scenes[name].nodes) + len(scenes[name].prototypes())
    for layer in layers:
        asset = Usd.Stage.Open(str(layer))
        for _, variant in lod_selections(asset, [asset.GetDefaultPrim()]):
            assert validation_errors(asset) == [], (layer.name, variant)


def per_corner(values: np.ndarray, interpolation: str, indices: np.ndarray) -> np.ndarray:
    """USD primvar values spread to the (3 m) face corners, as glTF stores them."""
    spread = {
        "constant": np.zeros(len(indices), dtype=np.int64),
        "uniform": np.arange(len(indices)) // 3,
        "vertex": indices,
        "faceVarying": np.arange(len(indices)),
    }[interpolation]
    assert spread.max() < len(values), (interpolation, len(values))
    return values[spread]


def corners(mesh, values: np.ndarray) -> np.ndarray:
    """A TriMesh's per-vertex ``values`` at its (3 m) face corners."""
    return values if mesh.indices is None else values[mesh.indices.ravel()]


@pytest.mark.parametrize("name", [*PRESETS, "smooth"])
def test_read_back_matches_the_scene(written, scenes, name: str) -> None:
    scene = scenes[name]
    stage = Usd.Stage.Open(str(written[name]))
    root = stage.GetDefaultPrim()
    children = [n.name for n in scene.nodes] + [i.name for i in scene.instancers]
    assert [p.GetName() for p in root.GetChildren()] == children
    for prim, variant in lod_selections(stage, [root.GetChild(n.name) for n in scene.nodes]):
        node = scene.node(prim.GetName())
        mesh = node.chain[int(variant[3:]) if variant else 0]
        geom = UsdGeom.Mesh(prim.GetPrimAtPath("Geom/mesh"))
        assert geom, (node.name, variant)
        points = as_np(geom.GetPointsAttr().Get())
        assert np.array_equal(as_np(geom.GetFaceVertexCountsAttr().Get()), [3] * mesh.face_count)
        indices = as_np(geom.GetFaceVertexIndicesAttr().Get())
        # The same triangles, corner for corner, with the same normals and colours.
        assert points.dtype == np.float32
        assert np.array_equal(points[indices], corners(mesh, mesh.positions))
        normals = as_np(geom.GetNormalsAttr().Get())
        interpolation = geom.GetNormalsInterpolation()
        assert np.array_equal(
            per_corner(normals, interpolation, indices), corners(mesh, mesh.normals)
        )
        if mesh.indices is None and mesh.welded is not None:
            # A flat-shaded soup: its welded points, one normal per face.
            assert len(points) == counts(node.levels[int(variant[3:]) if variant else 0])[0]
            assert interpolation == "uniform"
        elif mesh.indices is not None:
            assert np.array_equal(points, mesh.positions) and interpolation == "vertex"
        extent = as_np(geom.GetExtentAttr().Get())
        assert np.array_equal(extent, [mesh.positions.min(axis=0), mesh.positions.max(axis=0)])
        assert geom.GetSubdivisionSchemeAttr().Get() == "none"
        color = geom.GetDisplayColorPrimvar()
        values = as_np(color.ComputeFlattened())
        material = scene.materials[node.material]
        if mesh.colors is not None:
            spread = per_corner(values, color.GetInterpolation(), indices)
            assert np.array_equal(spread, corners(mesh, mesh.colors))
        else:
            assert color.GetInterpolation() == "constant"
            assert np.allclose(values, [material.diffuse])
        bound, _ = UsdShade.MaterialBindingAPI(geom.GetPrim()).ComputeBoundMaterial()
        assert bound.GetPath() == prim.GetPath().AppendPath(f"Materials/{material.name}")
        assert geom.GetPrim().HasAPI(UsdShade.MaterialBindingAPI)


def surface(material: UsdShade.Material) -> UsdShade.Shader:
    source, name, _ = material.ComputeSurfaceSource()
    assert name == "surface"
    return source


@pytest.mark.parametrize("name", ["volcanic", "earthlike"])
def test_materials_are_preview_surfaces(written, scenes, name: str) -> None:
    stage = Usd.Stage.Open(str(written[name]))
    for node in scenes[name].nodes:
        m = scenes[name].materials[node.material]
        path = stage.GetDefaultPrim().GetPath().AppendPath(f"{node.name}/Materials/{m.name}")
        shader = surface(UsdShade.Material(stage.GetPrimAtPath(path)))
        assert shader.GetIdAttr().Get() == "UsdPreviewSurface"
        spec = shader.GetInput("useSpecularWorkflow")
        assert spec.GetTypeName() == Sdf.ValueTypeNames.Int and spec.Get() == 1
        for input_name, value in [
            ("diffuseColor", m.diffuse),
            ("specularColor", m.specular),
            ("emissiveColor", m.emissive),
        ]:
            attr = shader.GetInput(input_name)
            assert attr.GetTypeName() == Sdf.ValueTypeNames.Color3f
            assert np.allclose(attr.Get(), value, rtol=1e-6)
        assert shader.GetInput("roughness").Get() == pytest.approx(roughness(m.shininess))
        assert shader.GetInput("opacity").Get() == pytest.approx(m.opacity)
        custom = shader.GetPrim().GetParent().GetCustomData()["planetbake"]
        assert np.allclose(custom["ambient"], m.ambient) and custom["shininess"] == m.shininess
        sources, _ = shader.GetInput("diffuseColor").GetConnectedSources()
        if m.vertex_colors:
            reader = UsdShade.Shader(sources[0].source.GetPrim())
            assert reader.GetIdAttr().Get() == "UsdPrimvarReader_float3"
            varname = reader.GetInput("varname")
            assert varname.GetTypeName() == Sdf.ValueTypeNames.String  # Sdr: string, not token
            assert varname.Get() == "displayColor"
        else:
            assert sources == []


@pytest.mark.parametrize("name", PRESETS)
def test_gltf_and_usd_describe_the_same_meshes(written, scenes, name: str) -> None:
    doc, binary = read_glb(write("glb", scenes[name], "planet")["planet.glb"])
    stage = Usd.Stage.Open(str(written[name]))
    root = stage.GetDefaultPrim()
    for prim, variant in lod_selections(stage, [root.GetChild(n.name) for n in scenes[name].nodes]):
        top = next(n for n in doc["nodes"] if n["name"] == prim.GetName())
        lod = int(variant[3:]) if variant else 0
        ids = top.get("extensions", {}).get("MSFT_lod", {}).get("ids", [])
        gnode = doc["nodes"][[doc["nodes"].index(top), *ids][lod]]
        primitive = doc["meshes"][gnode["mesh"]]["primitives"][0]
        position = primitive["attributes"]["POSITION"]
        geom = UsdGeom.Mesh(prim.GetPrimAtPath("Geom/mesh"))
        points = as_np(geom.GetPointsAttr().Get())
        usd_corners = points[as_np(geom.GetFaceVertexIndicesAttr().Get())]
        gltf_corners = accessor(doc, binary, position)
        if "indices" in primitive:
            gltf_corners = gltf_corners[accessor(doc, binary, primitive["indices"]).ravel()]
        assert np.array_equal(usd_corners, gltf_corners)
        acc = doc["accessors"][position]
        assert as_np(geom.GetExtentAttr().Get()).tolist() == [acc["min"], acc["max"]]


def test_stage_metadata_and_model_hierarchy(written, scenes) -> None:
    stage = Usd.Stage.Open(str(written["earthlike"]))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    root = stage.GetDefaultPrim()
    assert root.GetPath() == Sdf.Path("/earthlike") and root.IsA(UsdGeom.Xform)
    assert Usd.ModelAPI(root).GetKind() == "assembly"
    for prim in root.GetChildren():
        if prim.IsA(UsdGeom.PointInstancer):
            assert Usd.ModelAPI(prim).GetKind() == "group"
            continue
        assert Usd.ModelAPI(prim).GetKind() == "component" and prim.IsA(UsdGeom.Xform)
        assert prim.GetVariantSets().GetVariantSelection("lod") == (
            "LOD0" if prim.GetName() == "planet" else ""
        )
    data = stage.GetRootLayer().customLayerData
    assert data["seed"] == scenes["earthlike"].metadata["seed"] == 7
    for layer in (written["earthlike"].parent / "assets").iterdir():
        asset = Usd.Stage.Open(str(layer))
        assert UsdGeom.GetStageUpAxis(asset) == "Y" and asset.HasDefaultPrim()


def test_asset_layers_are_referenced_relatively(written) -> None:
    main = written["earthlike"]
    layer = Sdf.Layer.FindOrOpen(str(main))
    refs = {
        child.name: [r.assetPath for r in child.referenceList.prependedItems]
        for child in layer.GetPrimAtPath(layer.defaultPrim).nameChildren
        if child.typeName != "PointInstancer"
    }
    assert refs == {
        "planet": ["./assets/planet_planet.usdc"],
        "ocean": ["./assets/planet_ocean.usdc"],
        "rivers": ["./assets/planet_rivers.usdc"],  # earthlike has rivers and lakes
        "lakes": ["./assets/planet_lakes.usdc"],
    }
    for path in (main.parent / "assets").glob("planet_[po]*.usdc"):
        deps = Sdf.Layer.FindOrOpen(str(path)).GetCompositionAssetDependencies()
        assert list(deps) == ["./planet_materials.usdc"]
    stage = Usd.Stage.Open(str(main))
    for used in stage.GetUsedLayers():
        for dep in used.GetCompositionAssetDependencies():
            assert not os.path.isabs(dep) and dep.startswith("./")
    # No temporary folder of the writer leaks into the bytes.
    for path in main.parent.rglob("*.usdc"):
        assert b"planetbake-usd" not in path.read_bytes()


def _instance_scene() -> Scene:
    corners = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=np.float32)
    quad = make_mesh(corners, np.tile([0, 0, 1], (4, 1)), indices=np.array([[0, 1, 2], [1, 3, 2]]))
    rock = Material("rock", diffuse=(0.3, 0.3, 0.3), shininess=50.0, ambient=(0.1, 0.1, 0.1))
    sand = Material(
        "sand",
        diffuse=(0.9, 0.8, 0.5),
        shininess=50.0,
        ambient=(0.1, 0.1, 0.1),
        base="rock",
        overrides=("diffuse",),
    )
    wet = Material(
        "wet",
        diffuse=(0.3, 0.3, 0.3),
        shininess=200.0,
        ambient=(0.1, 0.1, 0.1),
        vertex_colors=True,
        base="rock",
        overrides=("shininess",),
    )
    nodes = (MeshNode("cliff", quad, "rock"), MeshNode("dune", quad, "sand"))
    return Scene("dunes", nodes, {"rock": rock, "sand": sand, "wet": wet})


def test_material_instance_specializes_its_base(tmp_path: Path) -> None:
    main = save(write("usda", _instance_scene(), "dunes"), tmp_path)
    layer = Sdf.Layer.FindOrOpen(str(tmp_path / "assets" / "dunes_materials.usda"))
    sand = layer.GetPrimAtPath("/Materials/sand")
    assert list(sand.specializesList.GetAddedOrExplicitItems()) == [Sdf.Path("/Materials/rock")]
    # The instance authors its override and nothing else.
    assert [p.name for p in sand.properties] == []
    assert list(sand.nameChildren.keys()) == ["PreviewSurface"]
    assert list(sand.nameChildren["PreviewSurface"].properties.keys()) == ["inputs:diffuseColor"]

    stage = Usd.Stage.Open(str(main))
    assert validation_errors(stage) == []
    mesh = stage.GetPrimAtPath("/dunes/dune/Geom/mesh")
    material, _ = UsdShade.MaterialBindingAPI(mesh).ComputeBoundMaterial()
    assert material.GetPath() == Sdf.Path("/dunes/dune/Materials/sand")
    assert material.GetBaseMaterialPath() == Sdf.Path("/dunes/dune/Materials/rock")
    shader = surface(material)
    assert shader.GetPath() == Sdf.Path("/dunes/dune/Materials/sand/PreviewSurface")
    assert np.allclose(shader.GetInput("diffuseColor").Get(), (0.9, 0.8, 0.5))
    rough = shader.GetInput("roughness").GetAttr()
    assert rough.Get() == pytest.approx(roughness(50.0))
    # Composed from the base, not authored on the instance.
    assert [s.path for s in rough.GetPropertyStack()] == [
        Sdf.Path("/Materials/rock/PreviewSurface.inputs:roughness")
    ]
    assert shader.GetInput("useSpecularWorkflow").Get() == 1
    assert np.allclose(material.GetPrim().GetCustomData()["planetbake"]["ambient"], 0.1)
    # An instance that adds vertex colours gets its own primvar reader.
    wet = surface(UsdShade.Material(stage.GetPrimAtPath("/dunes/dune/Materials/wet")))
    assert wet.GetInput("roughness").Get() == pytest.approx(roughness(200.0))
    (source,), _ = wet.GetInput("diffuseColor").GetConnectedSources()
    assert source.source.GetPath() == Sdf.Path("/dunes/dune/Materials/wet/DisplayColorReader")


def _digest(files: dict[str, bytes]) -> str:
    return hashlib.sha256(b"".join(k.encode() + v for k, v in sorted(files.items()))).hexdigest()


def test_usda_bytes_are_deterministic(scenes) -> None:
    a, b = write("usda", scenes["ice"], "planet"), write("usda", scenes["ice"], "planet")
    assert a == b


# usdc: measured byte-identical across writes, processes, PYTHONHASHSEED and
# PXR_WORK_THREAD_LIMIT (usd-core 26.11), so the manifest's hashes hold for it too.
USDC_DIGEST = """
from planetbake.pipeline import bake
from planetbake.preset import Preset
from planetbake.preset.loader import with_overrides
from planetbake.writers import write
from tests.test_usd import _digest
print(_digest(write("usdc", bake(with_overrides(Preset(), lod=3)), "planet")))
"""


def test_usdc_bytes_are_deterministic_across_writes_and_processes() -> None:
    scene = bake(with_overrides(Preset(), lod=3))
    here = _digest(write("usdc", scene, "planet"))
    assert _digest(write("usdc", scene, "planet")) == here
    env = {**os.environ, "PYTHONHASHSEED": "12345", "PXR_WORK_THREAD_LIMIT": "1"}
    proc = subprocess.run(
        [sys.executable, "-c", USDC_DIGEST],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        check=True,
    )
    assert proc.stdout.strip() == here


def test_usdz_is_an_aligned_zip_usd_opens(scenes, tmp_path: Path) -> None:
    files = write("usdz", scenes["earthlike"], "planet")
    assert list(files) == ["planet.usdz"]
    data = files["planet.usdz"]
    assert write("usdz", scenes["earthlike"], "planet")["planet.usdz"] == data
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        assert zf.testzip() is None
        infos = zf.infolist()
        assert infos[0].filename == "planet.usdc"  # the root layer comes first
        protos = {f"assets/planet_{p.name}.usdc" for p in scenes["earthlike"].prototypes()}
        assert {i.filename for i in infos} == {
            "planet.usdc",
            "assets/planet_materials.usdc",
            "assets/planet_planet.usdc",
            "assets/planet_ocean.usdc",
            "assets/planet_rivers.usdc",
            "assets/planet_lakes.usdc",
            *protos,
        }
        for info in infos:
            assert info.compress_type == zipfile.ZIP_STORED
            assert info.date_time == (1980, 1, 1, 0, 0, 0)  # no wall clock in the bytes
            start = info.header_offset + 30 + len(info.filename) + len(info.extra)
            assert start % 64 == 0
    path = tmp_path / "planet.usdz"
    path.write_bytes(data)
    stage = Usd.Stage.Open(str(path))
    assert stage.GetDefaultPrim().GetName() == "earthlike"
    meshes = [str(p.GetPath()) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    guides = [
        m for m in meshes if UsdGeom.Imageable(stage.GetPrimAtPath(m)).ComputePurpose() == "guide"
    ]
    assert guides and all("/Colliders/" in m for m in guides)  # the colliders, never drawn
    meshes = [m for m in meshes if m not in guides]
    water = ["/earthlike/rivers/Geom/mesh", "/earthlike/lakes/Geom/mesh"]  # earthlike's rivers
    assert meshes[:4] == ["/earthlike/planet/Geom/mesh", "/earthlike/ocean/Geom/mesh", *water]
    assert all("/Prototypes/" in m for m in meshes[4:]) and len(meshes) > 4
    for _ in lod_selections(stage):
        assert validation_errors(stage) == []


def test_importing_the_writers_does_not_import_pxr() -> None:
    code = "import sys, planetbake.writers as w; assert 'usdz' in w.WRITERS; print('pxr' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "False"


def test_st_is_glTF_uv_with_t_flipped(tmp_path: Path) -> None:
    scene = cube_scene()
    mesh = scene.nodes[0].mesh
    stage = Usd.Stage.Open(str(save(write("usda", scene, "box"), tmp_path)))
    geom = UsdGeom.Mesh(stage.GetPrimAtPath("/box/cube/Geom/mesh"))
    st = UsdGeom.PrimvarsAPI(geom).GetPrimvar("st")
    assert st.GetTypeName() == Sdf.ValueTypeNames.TexCoord2fArray
    assert st.GetInterpolation() == "vertex"  # an indexed mesh: one st per point
    values = as_np(st.ComputeFlattened())
    assert np.array_equal(values[:, 0], mesh.uvs[:, 0])
    assert np.array_equal(values[:, 1], np.float32(1.0) - mesh.uvs[:, 1])
    # The cube's first side has v = 1 (the image's bottom) at its first corner: t = 0.
    assert mesh.uvs[0, 1] == 1.0 and values[0, 1] == 0.0


# --- roles ----------------------------------------------------------------------


def test_every_node_and_instancer_records_its_role(written, scenes) -> None:
    scene = scenes["earthlike"]
    stage = Usd.Stage.Open(str(written["earthlike"]))
    root = stage.GetDefaultPrim()
    for node in scene.nodes:
        assert root.GetChild(node.name).GetCustomDataByKey("planetbake:role") == node.role
    assert {n.role for n in scene.nodes} == {Role.PLANET, Role.OCEAN, Role.RIVER, Role.LAKE}
    roles = {}
    for inst in scene.instancers:
        prim = root.GetChild(inst.name)
        assert prim.GetCustomDataByKey("planetbake") == {"role": str(inst.role)}
        roles[inst.name] = role_of(prim)
        for target in UsdGeom.PointInstancer(prim).GetPrototypesRel().GetTargets():
            mesh = stage.GetPrimAtPath(target).GetPrimAtPath("Geom/mesh")
            assert role_of(mesh) == Role.PROTOTYPE  # from the prototype's asset layer
    assert roles == {"vegetation": "ground", "rocks": "ground", "clouds": "airborne"}
    # Each asset layer says it on its own, for a studio referencing just one.
    asset = Sdf.Layer.FindOrOpen(str(written["earthlike"].parent / "assets/planet_planet.usdc"))
    assert asset.GetPrimAtPath("/planet").customData["planetbake"]["role"] == "planet"


def _checked(scene: Scene, tmp_path: Path) -> list[str]:
    """usd.geometry findings on the main layer of ``scene`` written as usdc."""
    save(write("usdc", scene, "planet"), tmp_path)
    runs = {r.check: r for r in check_usd(tmp_path, "planet.usdc")}
    assert runs["usd.open"].findings == ()
    return [f"{f.element}: {f.message}" for f in runs["usd.geometry"].findings]


def _moved(inst, index: int, factor: float):
    positions = np.array(inst.positions)
    positions[index] *= factor
    return _moved_to(inst, positions)


def _moved_to(inst, positions: np.ndarray):
    return replace(inst, instances=replace(inst.instances, positions=positions))


def test_instancers_are_checked_by_role_not_by_name(scenes, tmp_path: Path) -> None:
    scene = scenes["earthlike"]
    by_name = {i.name: i for i in scene.instancers}
    # Ground rocks named like a ring, one of them lifted off the ground; clouds
    # named like rocks, one of them sunk into the planet.
    ring = replace(_moved(by_name["rocks"], 3, 1.2), name="ring")
    rocks = replace(_moved(by_name["clouds"], 5, 0.5), name="rocks")
    renamed = replace(scene, instancers=(by_name["vegetation"], ring, rocks))
    found = _checked(renamed, tmp_path)
    n_ring, n_rocks = ring.count, rocks.count
    assert len(found) == 2, found
    assert found[0].startswith(
        f"/earthlike/ring.positions: 1 of {n_ring} instances are off the "
        "planet's surface, first instance 3 +"
    )
    assert found[1].startswith(
        f"/earthlike/rocks.positions: 1 of {n_rocks} airborne instances "
        "are inside the planet, first instance 5 at radius"
    )


def test_ring_instances_inside_the_planet_are_found(scenes, tmp_path: Path) -> None:
    scene = scenes["earthlike"]
    clouds = next(i for i in scene.instancers if i.role == Role.AIRBORNE)
    ring = replace(_moved(clouds, 0, 0.1), name="belt", role=Role.RING)
    found = _checked(scene.subset(scene.nodes, scene.name, (ring,)), tmp_path)
    assert len(found) == 1 and found[0].startswith(
        f"/earthlike/belt.positions: 1 of {ring.count} ring instances are inside the planet"
    )


def test_ground_instances_under_the_ocean_are_found(scenes, tmp_path: Path) -> None:
    scene = scenes["earthlike"]
    rocks = next(i for i in scene.instancers if i.name == "rocks")
    planet = scene.node("planet").mesh.triangles().astype(np.float64)
    radii = np.linalg.norm(planet.mean(axis=1), axis=1)
    deep = planet[np.argmin(radii)].mean(axis=0)  # the deepest sea floor
    positions = np.array(rocks.positions)
    positions[2] = deep
    found = _checked(
        scene.subset(scene.nodes, scene.name, (_moved_to(rocks, positions),)), tmp_path
    )
    assert len(found) == 1 and found[0].startswith(
        f"/earthlike/rocks.positions: 1 of {rocks.count} instances stand under the sea, "
        "first instance 2 where the ground is at"
    )


def test_a_prim_without_a_role_is_a_finding(scenes, tmp_path: Path) -> None:
    scene = scenes["earthlike"]
    save(write("usdc", scene, "planet"), tmp_path)
    layer = Sdf.Layer.FindOrOpen(str(tmp_path / "planet.usdc"))
    layer.GetPrimAtPath("/earthlike/clouds").customData = {}
    layer.Save()
    findings = [f.message for r in check_usd(tmp_path, "planet.usdc") for f in r.findings]
    assert findings == [
        "has role None (customData planetbake:role); expected one of ['ground', 'airborne', 'ring']"
    ]


# --- guarded opening ------------------------------------------------------------


def _open_findings(folder: Path, rel: str) -> list[str]:
    runs = check_usd(folder, rel)
    assert [r.check for r in runs] == ["usd.open"]  # nothing else ran on an unopened stage
    return [f.message for f in runs[0].findings]


def test_a_fifo_layer_is_a_finding_not_a_hang(tmp_path: Path) -> None:
    save(write("usdc", cube_scene(), "box"), tmp_path)
    fifo = tmp_path / "assets" / "box_cube.usdc"
    fifo.unlink()
    os.mkfifo(fifo)

    def rescue() -> None:
        # Should the guard fail, pxr blocks opening the FIFO (again on each retry); a
        # writer that opens and closes it ends each wait, so the test fails, not hangs.
        if done.wait(60):
            return
        while not done.is_set():
            try:
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:  # no reader waiting at this moment
                pass
            done.wait(0.2)

    done = threading.Event()
    threading.Thread(target=rescue, daemon=True).start()
    try:
        found = _open_findings(tmp_path, "box.usdc")
    finally:
        done.set()
    assert found == [
        "not opened: assets/box_cube.usdc: is not a regular file (a device, FIFO or socket)"
    ]


def test_a_symlink_out_of_the_folder_is_a_finding(tmp_path: Path) -> None:
    outside = tmp_path / "elsewhere"
    save(write("usdc", cube_scene(), "box"), outside)
    bake_dir = tmp_path / "bake"
    save(write("usdc", cube_scene(), "box"), bake_dir)
    materials = bake_dir / "assets" / "box_materials.usdc"
    materials.unlink()
    materials.symlink_to(outside / "assets" / "box_materials.usdc")
    assert _open_findings(bake_dir, "box.usdc") == [
        "not opened: assets/box_materials.usdc: resolves outside the bake folder"
    ]
    # The root layer itself, linked from outside.
    (bake_dir / "link.usdc").symlink_to(outside / "box.usdc")
    assert _open_findings(bake_dir, "link.usdc") == [
        "not opened: link.usdc: resolves outside the bake folder"
    ]


def test_guard_refuses_large_files_folders_and_missing_ones(tmp_path: Path) -> None:
    path = tmp_path / "a.usda"
    path.write_bytes(b"#usda 1.0\n" + b" " * 100)
    guard(path, tmp_path, limit=200)
    with pytest.raises(UnsafeInputError, match=r"a.usda: is 110 bytes, over the 100 bytes limit"):
        guard(path, tmp_path, limit=100)
    (tmp_path / "dir.usda").mkdir()
    with pytest.raises(UnsafeInputError, match="is a folder, not a file"):
        guard(tmp_path / "dir.usda", tmp_path)
    with pytest.raises(UnsafeInputError, match="no such file"):
        guard(tmp_path / "gone.usda", tmp_path)


def test_usdz_layers_inside_the_package_open(tmp_path: Path) -> None:
    save(write("usdz", cube_scene(), "box"), tmp_path)
    runs = check_usd(tmp_path, "box.usdz")
    assert [r.check for r in runs] == USD_RUNS
    assert [f for r in runs for f in r.findings] == []


def test_asset_layers_carry_levels_and_screen_coverage_in_lod_order(written, scenes) -> None:
    planet = scenes["earthlike"].node("planet")
    assert len(planet.coverage) == len(planet.chain) > 1
    layer = Sdf.Layer.FindOrOpen(str(written["earthlike"].parent / "assets/planet_planet.usdc"))
    data = layer.GetPrimAtPath("/planet").customData["planetbake"]
    assert list(data["levels"]) == list(planet.levels)
    assert list(data["screenCoverage"]) == list(planet.coverage)
    # MSFT_screencoverage's meaning, in USD too: LOD0 while the planet covers more
    # than half the screen, the threshold halving per level, the last level always.
    levels = planet.levels
    want = [0.5 ** (levels[0] - n + 1) for n in levels[:-1]] + [0.0]
    assert list(data["screenCoverage"]) == pytest.approx(want, abs=1e-6)
    assert data["screenCoverage"][0] == pytest.approx(0.5)


def test_a_texture_linked_from_outside_is_a_finding_and_the_stage_still_checks(
    tmp_path: Path,
) -> None:
    scene = cube_scene()
    ground = replace(scene.materials["ground"], texture=Texture("t.png", b"\x89PNG", "image/png"))
    scene = replace(scene, materials={**scene.materials, "ground": ground})
    save(write("usdc", scene, "box"), tmp_path / "bake")
    outside = tmp_path / "t.png"
    outside.write_bytes(b"\x89PNG")
    texture = tmp_path / "bake" / "assets" / "textures" / "t.png"
    texture.unlink()
    texture.symlink_to(outside)
    runs = {r.check: r for r in check_usd(tmp_path / "bake", "box.usdc")}
    assert [f.message for f in runs["usd.open"].findings] == [
        "assets/textures/t.png (named by assets/box_materials.usdc): resolves outside the bake "
        "folder"
    ]
    assert list(runs) == USD_RUNS


THREADED = """
from concurrent.futures import ThreadPoolExecutor
from planetbake.writers import write
from tests.helpers import planet_scene
scene = planet_scene()
with ThreadPoolExecutor(3) as pool:
    jobs = [pool.submit(write, fmt, scene, "tiny") for fmt in ("usdc", "usdz", "usda")]
    print(sorted(len(j.result()) for j in jobs))
"""


def test_usd_writers_on_threads_from_a_cold_pxr() -> None:
    # output.py writes the formats on threads; pxr's first import on several threads
    # at once left pxr.Usd without Stage (3 of 3 runs before the import lock), and
    # two stages authored at once deadlocked (CI, 2026-12-15): writers run one at a time.
    # Writers on threads once deadlocked inside pxr: the timeout turns a hang into a failure.
    proc = subprocess.run(
        [sys.executable, "-c", THREADED], capture_output=True, text=True, cwd=ROOT, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[1, 6, 6]"  # usdz, then 6 layers each of usdc and usda


def test_an_extent_that_does_not_bound_the_points_is_a_finding(tmp_path: Path) -> None:
    save(write("usdc", cube_scene(), "box"), tmp_path)
    layer = Sdf.Layer.FindOrOpen(str(tmp_path / "assets" / "box_cube.usdc"))
    extent = layer.GetAttributeAtPath("/cube/Geom/mesh.extent")
    assert np.array_equal(np.array(extent.default), [[-0.5] * 3, [0.5] * 3])
    extent.default = Vt.Vec3fArray([(-0.5, -0.5, -0.5), (0.5, 0.4, 0.5)])
    layer.Save()
    runs = {r.check: r for r in check_usd(tmp_path, "assets/box_cube.usdc")}
    assert [f"{f.element}: {f.message}" for f in runs["usd.geometry"].findings] == [
        "/cube/Geom/mesh.extent: is [[-0.5, -0.5, -0.5], [0.5, 0.4000000059604645, 0.5]], the "
        "points give [[-0.5, -0.5, -0.5], [0.5, 0.5, 0.5]]"
    ]
