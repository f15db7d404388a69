"""USD writer: .usda or .usdc layers, or one .usdz package.

Layout (every asset path relative, every layer a stage of its own with upAxis Y,
metersPerUnit 1, a default prim and the target's promises in its customLayerData,
so a studio can reference any of them)::

    {stem}.{ext}                      /<Scene> Xform, kind assembly; one child per
                                      scene node, kind component, referencing:
    assets/{stem}_{node}.{ext}        /<node> (component): Materials scope, the mesh
                                      (LOD_LAYOUTS), Colliders scope when it has any
    assets/{stem}_materials.{ext}     /Materials: every scene material, UsdPreviewSurface

``scene.target`` decides, and nothing else: ``usd_lods`` the LOD layout (``lod``:
a variant set 'lod' with the mesh at Geom/mesh; ``LOD``: Unreal's rule, a variant
set 'LOD' whose variants LOD0, LOD1, ... each hold one Mesh prim named after the
variant, directly under the asset root), ``usd_instancing`` how instancers are
written (INSTANCING: a PointInstancer group with a Prototypes group, or a group of
instanceable references), and the collider naming. The kinds form one contiguous
model hierarchy: the scene assembly, groups (instancers and their Prototypes), and
component assets; nothing below a component is a model.

Each asset layer references the materials layer into its own ``Materials`` scope, so
the asset is self-contained (its binding stays inside its namespace) while every
material is authored once. A material instance specializes its base and authors only
its overrides. ``.usdz`` packages the .usdc layers above, main layer first.

pxr is imported inside the functions: importing this module must stay cheap.
"""

from __future__ import annotations

import functools
import importlib
import json
import struct
import tempfile
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..geometry.mesh import TriMesh, face_rows, unique_rows, weld
from ..materials import Material, roughness
from ..scene import Collider, Instancer, MeshNode, Role, Scene
from . import register


@dataclass(frozen=True)
class LodLayout:
    """Where an asset layer puts its mesh and LOD chain (a ``target.usd_lods`` value).

    variant_set: the variant set's name, its variants LOD0, LOD1, ... (LOD0 most
    detailed and selected); mesh: the mesh prim's path below the asset root for
    LOD ``lod`` (``str.format`` field); holder: an Xform defined outside the
    variants that holds the mesh, or None when the mesh is the root's child.
    """

    variant_set: str
    mesh: str
    holder: str | None = None

    def mesh_path(self, lod: int) -> str:
        return self.mesh.format(lod=lod)


# target.usd_lods -> layout. "LOD" follows Unreal's USD importer (UsdUtils::
# IterateLODMeshes, Interchange's GetLODMesh): a prim with a variant set named
# exactly "LOD", whose variants are named LOD<N>, each holding one Mesh prim that
# is the prim's child named like the variant; any other Mesh child is a warning.
LOD_LAYOUTS: dict[str, LodLayout] = {
    "lod": LodLayout("lod", "Geom/mesh", holder="Geom"),
    "LOD": LodLayout("LOD", "LOD{lod}"),
}
LOD_SET = LOD_LAYOUTS["lod"].variant_set
COLLIDERS = "Colliders"  # the Scope below an asset root holding its collision pieces
# UsdPhysics.MeshCollisionAPI approximation by Collider.convex: a convex piece is
# its own hull; a simplified mesh collides as it is.
APPROXIMATION = {True: "convexHull", False: "none"}
# customData key of every node's and instancer's Role (customData["planetbake"]["role"]):
# what a prim is for, read by check and engines' import scripts instead of its name.
ROLE_KEY = "planetbake:role"
SURFACE = "PreviewSurface"
READER = "DisplayColorReader"
TEXTURE = "DiffuseTexture"
ST_READER = "STReader"

# Material field -> (UsdPreviewSurface input, Sdr type name, value of a Material).
_INPUTS = {
    "diffuse": ("diffuseColor", "Color3f", lambda m: m.diffuse),
    "specular": ("specularColor", "Color3f", lambda m: m.specular),
    "shininess": ("roughness", "Float", lambda m: roughness(m.shininess)),
    "emissive": ("emissiveColor", "Color3f", lambda m: m.emissive),
    "opacity": ("opacity", "Float", lambda m: m.opacity),
}
# Material fields without a UsdPreviewSurface input, kept in the prim's customData.
_CUSTOM = ("ambient", "shininess")


# pxr is not safe to drive from several Python threads at once: two threads
# importing it left pxr.Usd without Stage, and two threads authoring stages at
# once (output.py writes each format on a thread of its own, so usdc beside usdz)
# deadlocked inside pxr with the GIL held. Every USD writer therefore runs under
# one lock, which also covers the first import; glTF writing stays parallel.
_PXR_LOCK = threading.RLock()
_PXR_MODULES = (
    "Tf",
    "Gf",
    "Vt",
    "Sdf",
    "Kind",
    "Usd",
    "UsdGeom",
    "UsdShade",
    "UsdPhysics",
    "UsdUtils",
)


def _import_pxr() -> None:
    with _PXR_LOCK:
        for name in _PXR_MODULES:
            importlib.import_module(f"pxr.{name}")


def _one_at_a_time(
    fn: Callable[[Scene, str], dict[str, bytes]],
) -> Callable[[Scene, str], dict[str, bytes]]:
    """``fn`` (a USD writer) run under the pxr lock, after pxr's modules are imported."""

    @functools.wraps(fn)
    def locked(scene: Scene, stem: str) -> dict[str, bytes]:
        with _PXR_LOCK:
            _import_pxr()
            return fn(scene, stem)

    return locked


def _identifier(name: str) -> str:
    from pxr import Tf

    return Tf.MakeValidIdentifier(name)


def layer_paths(scene: Scene, stem: str, ext: str) -> dict[str, str]:
    """Relative file path of every layer: '' the main one, '@materials' the materials
    layer, node names their asset layers; '@texture:<material>' the images."""
    paths = {"": f"{stem}.{ext}", "@materials": f"assets/{stem}_materials.{ext}"}
    for node in asset_nodes(scene):
        paths[node.name] = f"assets/{stem}_{_identifier(node.name)}.{ext}"
    if len(set(paths.values())) != len(paths):
        raise ValueError(f"scene {scene.name!r}: node names give clashing USD layer names")
    for key, rel in texture_paths(scene).items():  # materials may share an image
        paths[key] = "assets/" + rel
    return paths


def asset_nodes(scene: Scene) -> list[MeshNode]:
    """Every mesh that gets an asset layer: the scene's nodes, then each distinct
    instancer prototype (by name)."""
    out = {n.name: n for n in scene.nodes}
    for proto in scene.prototypes():
        out.setdefault(proto.name, proto)
    return list(out.values())


def texture_paths(scene: Scene) -> dict[str, str]:
    """'@texture:<material>' -> path of its image relative to assets/ (textures/<file>).

    Identical images share one file; different images with one name get the
    material's name in front.
    """
    out: dict[str, str] = {}
    by_data: dict[bytes, str] = {}
    for m in scene.materials.values():
        if m.texture is None:
            continue
        if m.texture.data not in by_data:
            rel = f"textures/{m.texture.name}"
            if rel in by_data.values():
                rel = f"textures/{_identifier(m.name)}_{m.texture.name}"
            by_data[m.texture.data] = rel
        out[f"@texture:{m.name}"] = by_data[m.texture.data]
    return out


def _stage_metadata(stage, default_prim: str) -> None:
    """upAxis Y, metersPerUnit 1 and the default prim (a root prim's name)."""
    from pxr import UsdGeom

    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, UsdGeom.LinearUnits.meters)
    stage.GetRootLayer().defaultPrim = default_prim


# --- materials ------------------------------------------------------------------


def _set_input(shader, field: str, m: Material) -> None:
    from pxr import Gf, Sdf

    name, type_name, get = _INPUTS[field]
    value = get(m)
    value = Gf.Vec3f(*value) if type_name == "Color3f" else float(value)
    shader.CreateInput(name, getattr(Sdf.ValueTypeNames, type_name)).Set(value)


def _connect_vertex_colors(stage, material_path, shader) -> None:
    """diffuseColor <- UsdPrimvarReader_float3('displayColor'), the only way vertex
    colours reach UsdPreviewSurface renderers."""
    from pxr import Sdf, UsdShade

    reader = UsdShade.Shader.Define(stage, material_path.AppendChild(READER))
    reader.CreateIdAttr("UsdPrimvarReader_float3")
    # Sdr declares varname as a string (older docs and the old compliance checker
    # used a token); the ShaderSdrCompliance validator wants the Sdr type.
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("displayColor")
    out = reader.CreateOutput("result", Sdf.ValueTypeNames.Float3)
    diffuse = shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f)
    diffuse.ConnectToSource(out)


def _connect_texture(stage, material_path, shader, m: Material, file: str) -> None:
    """diffuseColor <- UsdUVTexture(file, sRGB) sampled at primvar 'st'; the texture's
    scale carries the diffuse colour, so diffuse still multiplies the image."""
    from pxr import Gf, Sdf, UsdShade

    st = UsdShade.Shader.Define(stage, material_path.AppendChild(ST_READER))
    st.CreateIdAttr("UsdPrimvarReader_float2")
    st.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
    st_out = st.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    tex = UsdShade.Shader.Define(stage, material_path.AppendChild(TEXTURE))
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(file))
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
    tex.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
    tex.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
    tex.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*m.diffuse, 1.0))
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(st_out)
    rgb = tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(rgb)


def _phong_custom(prim, m: Material, fields) -> None:
    """Phong values with no UsdPreviewSurface input; customData dictionaries compose
    key by key, so an instance authors only the keys it overrides."""
    from pxr import Gf

    for field in fields:
        value = getattr(m, field)
        value = Gf.Vec3f(*value) if isinstance(value, tuple) else float(value)
        prim.SetCustomDataByKey(f"planetbake:{field}", value)


def _base_material(stage, path, m: Material, texture: str | None = None) -> None:
    """A Material with its own UsdPreviewSurface, every input authored.

    texture: the image's asset path relative to the materials layer, if any.
    """
    from pxr import Sdf, UsdShade

    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, path.AppendChild(SURFACE))
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
    for field in _INPUTS:
        _set_input(shader, field, m)
    if texture is not None:
        _connect_texture(stage, path, shader, m, texture)
    elif m.vertex_colors:
        # The authored diffuseColor stays as the value a renderer falls back to.
        _connect_vertex_colors(stage, path, shader)
    surface = shader.CreateOutput("surface", Sdf.ValueTypeNames.Token)
    material.CreateSurfaceOutput().ConnectToSource(surface)
    _phong_custom(material.GetPrim(), m, _CUSTOM)
    material.GetPrim().SetCustomDataByKey("planetbake:vertexColors", bool(m.vertex_colors))


def _instance_material(
    stage, path, m: Material, base: Material, base_path, texture: str | None = None
) -> None:
    """A Material specializing ``base_path``: it authors only ``m.overrides`` (and a
    vertex-colour switch when it differs from its base); the rest composes."""
    from pxr import Sdf, UsdShade

    material = UsdShade.Material.Define(stage, path)
    material.SetBaseMaterialPath(base_path)
    shader = UsdShade.Shader(stage.OverridePrim(path.AppendChild(SURFACE)))
    for field in m.overrides:
        if field in _INPUTS:
            _set_input(shader, field, m)
    _phong_custom(material.GetPrim(), m, [f for f in _CUSTOM if f in m.overrides])
    if "texture" in m.overrides and texture is not None:
        _connect_texture(stage, path, shader, m, texture)
    elif m.vertex_colors != base.vertex_colors:
        material.GetPrim().SetCustomDataByKey("planetbake:vertexColors", m.vertex_colors)
        if m.vertex_colors:
            _connect_vertex_colors(stage, path, shader)
        else:
            # An explicit empty connection list hides the base's primvar reader.
            diffuse = shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f)
            diffuse.GetAttr().SetConnections([])


def _write_materials(path: Path, scene: Scene) -> None:
    """/Materials with one UsdShade.Material per scene material, in scene order."""
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.CreateNew(str(path))
    root = UsdGeom.Scope.Define(stage, "/Materials").GetPath()
    _stage_metadata(stage, "Materials")
    stage.GetRootLayer().customLayerData = _layer_data(scene)
    textures = texture_paths(scene)
    for m in scene.materials.values():
        mpath = root.AppendChild(_identifier(m.name))
        rel = textures.get(f"@texture:{m.name}")
        texture = "./" + rel if rel else None  # relative to assets/, where this layer is
        if m.base is None:
            _base_material(stage, mpath, m, texture)
            continue
        if m.base not in scene.materials:
            raise ValueError(f"material {m.name!r}: its base {m.base!r} is not in the scene")
        base = scene.materials[m.base]
        base_path = root.AppendChild(_identifier(base.name))
        _instance_material(stage, mpath, m, base, base_path, texture)
    stage.GetRootLayer().Save()


# --- meshes ---------------------------------------------------------------------


def mesh_arrays(mesh: TriMesh) -> dict[str, tuple[np.ndarray, str]]:
    """The USD arrays of a TriMesh with their interpolation, by attribute name.

    points (p, 3) float32 and faceVertexIndices (3 m,) int32 ("vertex");
    faceVertexCounts (m,) int32 ("uniform"); normals, displayColor (when the
    mesh has colours) and st (when it has uvs, t up) float32; biome (m,) int32
    ("uniform") for a soup with ``TriMesh.biome`` (its faces'), per point for an
    indexed mesh; flow (float32, per corner) for a river's ``TriMesh.flow``.

    An indexed mesh gives everything per point ("vertex"). A soup writes its
    welded points: the ones it knows (``TriMesh.welded``, the planet's), else
    its corners merged by equal float32 position (``geometry.mesh.weld``, the
    flat-shaded assets'); data equal on a face's three corners, as a
    flat-shaded soup's normals and face colours are, is written once per face
    ("uniform", which USD names for faceted shading, so the look stays
    faceted), other corner data per face corner ("faceVarying"). A level-8
    planet is 45 MB instead of 140.
    """
    out: dict[str, tuple[np.ndarray, str]] = {}
    corners = "vertex"
    if mesh.indices is not None:
        points, indices = mesh.positions, mesh.indices.reshape(-1)
    else:
        welded = mesh.welded if mesh.welded is not None else weld(mesh.triangles())
        points, faces = welded
        indices, corners = faces.reshape(-1), "faceVarying"
    out["points"] = (np.ascontiguousarray(points, dtype=np.float32), "vertex")
    out["faceVertexCounts"] = (np.full(mesh.face_count, 3, dtype=np.int32), "uniform")
    out["faceVertexIndices"] = (np.ascontiguousarray(indices, dtype=np.int32), "vertex")
    st = None
    if mesh.uvs is not None:
        # USD's t runs up the image, glTF's v down it.
        st = np.array(mesh.uvs, dtype=np.float32)
        st[:, 1] = 1.0 - st[:, 1]
    for name, data in (("normals", mesh.normals), ("displayColor", mesh.colors), ("st", st)):
        if data is None:
            continue
        data = np.ascontiguousarray(data, dtype=np.float32)
        face = face_rows(data) if mesh.indices is None and name != "st" else None
        if face is not None:
            out[name] = (face, "uniform")
        else:
            out[name] = (data, corners)
    if mesh.biome is not None:
        if mesh.indices is None:  # a soup's corners carry their face's biome
            out["biome"] = (np.ascontiguousarray(mesh.biome[0::3], dtype=np.int32), "uniform")
        else:
            out["biome"] = (np.ascontiguousarray(mesh.biome, dtype=np.int32), "vertex")
    if mesh.flow is not None:  # a river's corners: each its cross-section's, in face order
        out["flow"] = (np.ascontiguousarray(mesh.flow, dtype=np.float32), corners)
    return out


def indexed(values: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """``values`` (n, k) float32 as (distinct rows (d, k), indices (n,) int32) when
    any row repeats, else None. Rows compare as float32 values, sorted
    (``geometry.mesh.unique_rows``), so the output is a pure function of
    ``values`` (a planet's face colours are a palette of a few dozen colours: 12
    bytes a face become 4). Any repeat, not only where indexing is smaller: USD
    asset validators ask it of every non-constant primvar (omniverse-asset-validator
    IndexedPrimvarChecker, VG_009: "an indexed primvar can be used in such cases to
    optimize for data storage"); a small prototype whose 40 face colours hold one
    repeat grows by under 4 bytes a face."""
    distinct, inverse = unique_rows(values)
    if distinct.shape[0] == values.shape[0]:
        return None
    return np.ascontiguousarray(distinct, dtype=np.float32), inverse.reshape(-1).astype(np.int32)


Packed = tuple[np.ndarray, np.ndarray] | None  # indexed()'s answer


@dataclass(frozen=True)
class PreparedMesh:
    """What ``_define_mesh`` authors for a mesh, made by ``prepare_mesh`` (numpy
    only, no pxr: it may run on another thread while stages are authored)."""

    arrays: dict[str, tuple[np.ndarray, str]]  # mesh_arrays
    packed: dict[str, Packed]  # indexed() of displayColor and st


def prepare_mesh(mesh: TriMesh) -> PreparedMesh:
    """``mesh_arrays(mesh)`` and the indexed form of its colours and uvs."""
    a = mesh_arrays(mesh)
    packed: dict[str, Packed] = {
        name: indexed(a[name][0]) for name in ("displayColor", "st") if name in a
    }
    if "flow" in a:
        packed["flow"] = indexed(a["flow"][0].reshape(-1, 1))
    return PreparedMesh(a, packed)


def _set_primvar(primvar, values: np.ndarray, array_type, packed: Packed) -> None:
    """Author ``values`` on ``primvar``, indexed when any value repeats (``packed``:
    ``indexed(values)``)."""
    from pxr import Vt

    if packed is None:
        primvar.Set(array_type.FromNumpy(values))
        return
    distinct, indices = packed
    primvar.Set(array_type.FromNumpy(distinct))
    primvar.SetIndices(Vt.IntArray.FromNumpy(indices))


def _define_mesh(
    stage,
    path,
    mesh: TriMesh,
    material: Material | None = None,
    material_path=None,
    prepared: PreparedMesh | None = None,
    biome_names: tuple[str, ...] = (),
):
    """A UsdGeom.Mesh at ``path``; bound to ``material`` (at ``material_path``) when given.
    ``prepared``: ``prepare_mesh(mesh)``, when it was made ahead; biome_names: what the
    mesh's ``biome`` primvar indices mean (its customData ``biomes``)."""
    from pxr import Sdf, UsdGeom, UsdShade, Vt

    if prepared is None:
        prepared = prepare_mesh(mesh)
    a = prepared.arrays
    geom = UsdGeom.Mesh.Define(stage, path)
    geom.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    points = Vt.Vec3fArray.FromNumpy(a["points"][0])
    geom.CreatePointsAttr(points)
    geom.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(a["faceVertexCounts"][0]))
    geom.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(a["faceVertexIndices"][0]))
    if "normals" in a:
        # The attribute, not primvars:normals: every reader knows it, and indexing
        # would not pay (a faceted mesh's face normals are all distinct).
        normals, interpolation = a["normals"]
        geom.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(normals))
        geom.SetNormalsInterpolation(interpolation)
    # The float32 min and max of the points, in C++ (8x faster than numpy's axis-0 min/max).
    geom.CreateExtentAttr(UsdGeom.PointBased.ComputeExtent(points))
    if "displayColor" in a:
        colors, interpolation = a["displayColor"]
        primvar = geom.CreateDisplayColorPrimvar(interpolation)
        _set_primvar(primvar, colors, Vt.Vec3fArray, prepared.packed["displayColor"])
    elif material is not None:
        # Viewers and Unity's default import read displayColor, not the material.
        diffuse = np.array([material.diffuse], dtype=np.float32)
        geom.CreateDisplayColorPrimvar("constant").Set(Vt.Vec3fArray.FromNumpy(diffuse))
        if material.blended:
            opacity = np.array([material.opacity], dtype=np.float32)
            geom.CreateDisplayOpacityPrimvar("constant").Set(Vt.FloatArray.FromNumpy(opacity))
    if "st" in a:
        values, interpolation = a["st"]
        st = UsdGeom.PrimvarsAPI(geom).CreatePrimvar(
            "st", Sdf.ValueTypeNames.TexCoord2fArray, interpolation
        )
        _set_primvar(st, values, Vt.Vec2fArray, prepared.packed["st"])
    if "biome" in a:
        values, interpolation = a["biome"]
        biome = UsdGeom.PrimvarsAPI(geom).CreatePrimvar(
            "biome", Sdf.ValueTypeNames.IntArray, interpolation
        )
        biome.Set(Vt.IntArray.FromNumpy(values))
        biome.GetAttr().SetCustomDataByKey("biomes", Vt.StringArray(list(biome_names)))
    if "flow" in a:
        # A river corner's distance to its mouth (planet radii): check reads the flow from it.
        values, interpolation = a["flow"]
        flow = UsdGeom.PrimvarsAPI(geom).CreatePrimvar(
            "flow", Sdf.ValueTypeNames.FloatArray, interpolation
        )
        packed = prepared.packed["flow"]
        if packed is not None:
            values, index = packed[0].reshape(-1), packed[1]
            flow.SetIndices(Vt.IntArray.FromNumpy(index))
        flow.Set(Vt.FloatArray.FromNumpy(np.ascontiguousarray(values)))
    if material_path is not None:
        target = UsdShade.Material(stage.GetPrimAtPath(material_path))
        UsdShade.MaterialBindingAPI.Apply(geom.GetPrim()).Bind(target)
    return geom


def _layer_data(scene: Scene, **more: object) -> dict:
    """customLayerData of every layer: what the bake's target promises (check reads it)."""
    return {**more, "target": {k: str(v) for k, v in scene.target.promises().items()}}


def collider_name(scene: Scene, collider: Collider, index: int) -> str:
    """The prim name of piece ``index`` of ``collider``: the target's collider naming
    (``targets.colliders``: ``UCX_planet_00`` for Unreal, ``planet_collider`` ...),
    made a valid identifier."""
    from ..targets.colliders import naming

    scheme = naming(scene.target.colliders)
    count = len(collider.pieces)
    return _identifier(scheme.name(collider.owner, index, count, collider.convex))


def _define_colliders(stage, root, scene: Scene, colliders: list[Collider]) -> None:
    """/<root>/Colliders/<piece>: one guide-purpose Mesh per piece of each collider, with
    UsdPhysics CollisionAPI and MeshCollisionAPI (convexHull for a convex piece, none
    for a simplified mesh) and Role.COLLIDER in customData; in the owner's frame."""
    from pxr import UsdGeom, UsdPhysics

    scope = UsdGeom.Scope.Define(stage, root.AppendChild(COLLIDERS)).GetPrim()
    for collider in colliders:
        for i, piece in enumerate(collider.pieces):
            name = _identifier(collider_name(scene, collider, i))
            geom = _define_mesh(stage, scope.GetPath().AppendChild(name), piece)
            geom.CreatePurposeAttr(UsdGeom.Tokens.guide)
            prim = geom.GetPrim()
            UsdPhysics.CollisionAPI.Apply(prim)
            mesh_api = UsdPhysics.MeshCollisionAPI.Apply(prim)
            mesh_api.CreateApproximationAttr(APPROXIMATION[collider.convex])
            prim.SetCustomDataByKey(ROLE_KEY, str(Role.COLLIDER))
            prim.SetCustomDataByKey("planetbake:tolerance", float(collider.tolerance))


def _write_asset(
    path: Path,
    node: MeshNode,
    scene: Scene,
    materials_file: str,
    prepared: list[PreparedMesh] | None = None,
) -> None:
    """/<node>: kind component, its Role in customData, Materials scope referencing
    ``materials_file``, the mesh where the target's LOD layout puts it (a variant per
    level for a LOD chain), and the colliders that stand for it. ``prepared``:
    ``prepare_mesh`` of each mesh of ``node.chain``, when made ahead."""
    from pxr import Kind, Sdf, Usd, UsdGeom, Vt

    layout = LOD_LAYOUTS[scene.target.usd_lods]
    stage = Usd.Stage.CreateNew(str(path))
    root = UsdGeom.Xform.Define(stage, "/" + _identifier(node.name))
    prim = root.GetPrim()
    _stage_metadata(stage, prim.GetName())
    stage.GetRootLayer().customLayerData = _layer_data(scene)
    Usd.ModelAPI(prim).SetKind(Kind.Tokens.component)
    prim.SetCustomDataByKey(ROLE_KEY, str(node.role))
    if node.levels:
        levels = Vt.IntArray.FromNumpy(np.array(node.levels, dtype=np.int32))
        prim.SetCustomDataByKey("planetbake:levels", levels)
    if node.coverage:
        coverage = Vt.DoubleArray.FromNumpy(np.array(node.coverage, dtype=np.float64))
        prim.SetCustomDataByKey("planetbake:screenCoverage", coverage)
    materials = stage.DefinePrim(root.GetPath().AppendChild("Materials"), "Scope")
    materials.GetReferences().AddReference(Sdf.Reference(materials_file))
    material = scene.materials[node.material]
    material_path = materials.GetPath().AppendChild(_identifier(material.name))
    if layout.holder is not None:
        UsdGeom.Xform.Define(stage, root.GetPath().AppendPath(layout.holder))
    chain = node.chain
    ahead = prepared if prepared is not None else [None] * len(chain)
    names = scene.biomes.names if scene.biomes is not None else ()
    if len(chain) == 1:
        mesh_path = root.GetPath().AppendPath(layout.mesh_path(0))
        _define_mesh(stage, mesh_path, chain[0], material, material_path, ahead[0], names)
    else:
        vset = prim.GetVariantSets().AddVariantSet(layout.variant_set)
        for i, mesh in enumerate(chain):
            name = f"LOD{i}"
            vset.AddVariant(name)
            vset.SetVariantSelection(name)
            with vset.GetVariantEditContext():
                mesh_path = root.GetPath().AppendPath(layout.mesh_path(i))
                _define_mesh(stage, mesh_path, mesh, material, material_path, ahead[i], names)
        vset.SetVariantSelection("LOD0")
    colliders = [c for c in scene.colliders if c.owner == node.name]
    if colliders:
        _define_colliders(stage, root.GetPath(), scene, colliders)
    stage.GetRootLayer().Save()


def _write_main(path: Path, scene: Scene, paths: dict[str, str]) -> None:
    """/<Scene> assembly with one referencing component per node, and a group per
    instancer written the target's way (INSTANCING).

    Authored through Sdf on a stage masked to nothing, so writing it never
    composes (and loads) the asset layers.
    """
    from pxr import Kind, Sdf, Usd

    layer = Sdf.Layer.CreateNew(str(path))
    root = Sdf.CreatePrimInLayer(layer, "/" + _identifier(scene.name))
    root.specifier, root.typeName, root.kind = Sdf.SpecifierDef, "Xform", Kind.Tokens.assembly
    for node in scene.nodes:
        child = Sdf.PrimSpec(root, _identifier(node.name), Sdf.SpecifierDef, "Xform")
        child.kind = Kind.Tokens.component
        child.referenceList.Prepend(Sdf.Reference("./" + paths[node.name]))
    write_instancer = INSTANCING[scene.target.usd_instancing]
    for inst in scene.instancers:
        write_instancer(root, inst, paths)
    layer.customLayerData = _layer_data(
        scene,
        generator=f"planetbake {__version__}",
        seed=int(scene.metadata.get("seed", 0)),
        metadata=json.dumps(scene.metadata, sort_keys=True, separators=(",", ":")),
    )
    stage = Usd.Stage.OpenMasked(layer, Usd.StagePopulationMask())
    _stage_metadata(stage, root.name)
    layer.Save()


def _point_instancer(root, inst: Instancer, paths: dict[str, str]) -> None:
    """A UsdGeom.PointInstancer (authored as Sdf specs, kind group) whose Prototypes
    scope (kind group, so the component prototypes sit in a contiguous model
    hierarchy) references the prototypes' asset layers; orientations in half
    precision (quath), as USD wants."""
    from pxr import Kind, Sdf, Vt

    prim = Sdf.PrimSpec(root, _identifier(inst.name), Sdf.SpecifierDef, "PointInstancer")
    prim.kind = Kind.Tokens.group
    prim.customData = {"planetbake": {"role": str(inst.role)}}  # ROLE_KEY, as an Sdf dict
    protos = Sdf.PrimSpec(prim, "Prototypes", Sdf.SpecifierDef, "Scope")
    protos.kind = Kind.Tokens.group
    targets = []
    for proto in inst.prototypes:
        spec = Sdf.PrimSpec(protos, _identifier(proto.name), Sdf.SpecifierDef, "Xform")
        spec.referenceList.Prepend(Sdf.Reference("./" + paths[proto.name]))
        targets.append(spec.path)
    rel = Sdf.RelationshipSpec(prim, "prototypes", custom=False)
    rel.targetPathList.explicitItems = targets
    values = {
        "protoIndices": (Sdf.ValueTypeNames.IntArray, Vt.IntArray.FromNumpy(inst.proto_indices)),
        "positions": (Sdf.ValueTypeNames.Point3fArray, Vt.Vec3fArray.FromNumpy(inst.positions)),
        "orientations": (
            Sdf.ValueTypeNames.QuathArray,
            # (n, 4) half as (x, y, z, w): the layout Vt.QuathArray reads.
            Vt.QuathArray.FromNumpy(np.ascontiguousarray(inst.rotations, dtype=np.float16)),
        ),
        "scales": (Sdf.ValueTypeNames.Float3Array, Vt.Vec3fArray.FromNumpy(inst.scales)),
    }
    for name, (type_name, value) in values.items():
        attr = Sdf.AttributeSpec(prim, name, type_name)
        attr.default = value


XFORM_OPS = ("xformOp:translate", "xformOp:orient", "xformOp:scale")


def instance_names(inst: Instancer) -> list[str]:
    """The prim name of each instance of ``inst``, in instance order:
    <prototype>_<index>, the index zero-padded to the instancer's count."""
    width = len(str(max(inst.count - 1, 0)))
    protos = [_identifier(p.name) for p in inst.prototypes]
    return [f"{protos[k]}_{i:0{width}d}" for i, k in enumerate(inst.proto_indices.tolist())]


def _instanceable_references(root, inst: Instancer, paths: dict[str, str]) -> None:
    """An Xform group (kind group) with one Xform per instance, ``instanceable``, referencing
    its prototype's asset layer, placed by translate (float3), orient (quatf: full
    precision, where a PointInstancer holds half) and scale (float3) in that order,
    which is the PointInstancer's own composition, so world transforms agree."""
    from pxr import Gf, Kind, Sdf, Vt

    group = Sdf.PrimSpec(root, _identifier(inst.name), Sdf.SpecifierDef, "Xform")
    group.kind = Kind.Tokens.group
    group.customData = {"planetbake": {"role": str(inst.role)}}  # ROLE_KEY, as an Sdf dict
    refs = [Sdf.Reference("./" + paths[p.name]) for p in inst.prototypes]
    order = Vt.TokenArray(XFORM_OPS)
    positions = inst.positions.tolist()
    rotations = inst.rotations.tolist()
    scales = inst.scales.tolist()
    for i, (name, k) in enumerate(
        zip(instance_names(inst), inst.proto_indices.tolist(), strict=True)
    ):
        spec = Sdf.PrimSpec(group, name, Sdf.SpecifierDef, "Xform")
        spec.instanceable = True
        spec.referenceList.Prepend(refs[k])
        x, y, z, w = rotations[i]
        for op, type_name, value in (
            ("xformOp:translate", Sdf.ValueTypeNames.Float3, Gf.Vec3f(*positions[i])),
            ("xformOp:orient", Sdf.ValueTypeNames.Quatf, Gf.Quatf(w, x, y, z)),
            ("xformOp:scale", Sdf.ValueTypeNames.Float3, Gf.Vec3f(*scales[i])),
        ):
            Sdf.AttributeSpec(spec, op, type_name).default = value
        uniform = Sdf.VariabilityUniform
        ops = Sdf.AttributeSpec(spec, "xformOpOrder", Sdf.ValueTypeNames.TokenArray, uniform)
        ops.default = order


# An asset of at least this many faces (all its LODs) has its arrays made ahead.
AHEAD_FACES = 100_000

# target.usd_instancing -> how an instancer is written below the scene root.
INSTANCING: dict[str, Callable] = {
    "point_instancer": _point_instancer,
    "instanceable": _instanceable_references,
}


def write_layers(scene: Scene, stem: str, ext: str, folder: Path) -> dict[str, str]:
    """Write every layer of ``scene`` below ``folder``; returns ``layer_paths``."""
    _import_pxr()
    paths = layer_paths(scene, stem, ext)
    owners = {n.name for n in asset_nodes(scene)}
    for collider in scene.colliders:
        if collider.owner not in owners:
            raise ValueError(f"collider of {collider.owner!r}: no such node or prototype")
    (folder / "assets").mkdir(parents=True, exist_ok=True)
    for m in scene.materials.values():
        key = f"@texture:{m.name}"
        if key in paths:
            (folder / paths[key]).parent.mkdir(parents=True, exist_ok=True)
            (folder / paths[key]).write_bytes(m.texture.data)  # type: ignore[union-attr]
    materials_ref = "./" + Path(paths["@materials"]).name  # relative to assets/
    nodes = asset_nodes(scene)
    # The largest asset's arrays (the planet's LODs: welding, per-face checks,
    # indexing) are made on a second thread while the other layers are
    # authored, then its layer last; each layer is its own file, so the order
    # changes no byte. numpy only there: pxr is already loaded (writers.prepare).
    big = max(nodes, key=lambda n: sum(m.face_count for m in n.chain), default=None)
    if big is not None and sum(m.face_count for m in big.chain) < AHEAD_FACES:
        big = None
    with ThreadPoolExecutor(1) as pool:
        ahead = pool.submit(lambda: [prepare_mesh(m) for m in big.chain]) if big else None
        _write_materials(folder / paths["@materials"], scene)
        for node in nodes:
            if node is not big:
                _write_asset(folder / paths[node.name], node, scene, materials_ref)
        if big is not None and ahead is not None:
            _write_asset(folder / paths[big.name], big, scene, materials_ref, ahead.result())
    _write_main(folder / paths[""], scene, paths)
    return paths


def _layers_as_bytes(scene: Scene, stem: str, ext: str) -> dict[str, bytes]:
    with tempfile.TemporaryDirectory(prefix="planetbake-usd-") as tmp:
        paths = write_layers(scene, stem, ext, Path(tmp))
        return {rel: (Path(tmp) / rel).read_bytes() for rel in sorted(set(paths.values()))}


@_one_at_a_time
def to_usda(scene: Scene, stem: str) -> dict[str, bytes]:
    """``{stem}.usda`` and its ``assets/*.usda`` layers."""
    return _layers_as_bytes(scene, stem, "usda")


@_one_at_a_time
def to_usdc(scene: Scene, stem: str) -> dict[str, bytes]:
    """``{stem}.usdc`` and its ``assets/*.usdc`` layers."""
    return _layers_as_bytes(scene, stem, "usdc")


@_one_at_a_time
def to_usdz(scene: Scene, stem: str) -> dict[str, bytes]:
    """``{stem}.usdz``: the .usdc layers in one package, the main layer first."""
    _import_pxr()
    from pxr import Sdf, UsdUtils

    with tempfile.TemporaryDirectory(prefix="planetbake-usdz-") as tmp:
        folder = Path(tmp) / "layers"
        paths = write_layers(scene, stem, "usdc", folder)
        package = Path(tmp) / f"{stem}.usdz"
        if not UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(folder / paths[""])), str(package)):
            raise RuntimeError(f"{stem}.usdz: packaging failed")
        return {f"{stem}.usdz": fixed_zip_times(package.read_bytes())}


# 1980-01-01 00:00:00, the earliest DOS date a zip entry can hold.
_DOS_TIME, _DOS_DATE = 0, (1 << 5) | 1


def fixed_zip_times(data: bytes) -> bytes:
    """``data`` (a zip) with every entry's modification time set to 1980-01-01.

    Sdf's zip writer stamps entries with the wall clock; patching the fixed-size
    fields in place keeps sizes, offsets and usdz's 64-byte alignment.
    """
    out = bytearray(data)
    end = data.rfind(b"PK\x05\x06")
    if end < 0:
        raise ValueError("not a zip file: no end of central directory")
    count, _, offset = struct.unpack_from("<HII", data, end + 10)
    for _ in range(count):
        if data[offset : offset + 4] != b"PK\x01\x02":
            raise ValueError("zip central directory is malformed")
        name_len, extra_len, comment_len = struct.unpack_from("<HHH", data, offset + 28)
        (local,) = struct.unpack_from("<I", data, offset + 42)
        if data[local : local + 4] != b"PK\x03\x04":
            raise ValueError("zip local header is malformed")
        struct.pack_into("<HH", out, offset + 12, _DOS_TIME, _DOS_DATE)
        struct.pack_into("<HH", out, local + 10, _DOS_TIME, _DOS_DATE)
        offset += 46 + name_len + extra_len + comment_len
    return bytes(out)


def _prepare(scene: Scene) -> None:
    """usd-core's modules (writers.prepare), before the writers' threads start."""
    _import_pxr()


register("usda", to_usda, _prepare)
register("usdc", to_usdc, _prepare)
register("usdz", to_usdz, _prepare)
