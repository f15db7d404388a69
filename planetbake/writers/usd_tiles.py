"""tiles.usda / tiles.usdc: the hex tiles (``output.tiles``) as one USD layer.

/Tiles (an Xform, kind component, customData planetbake:role "tiles") holding one
UsdGeom.Mesh ``Mesh``: the tiles' triangles as tiles.glb has them (the same points
and order), uniform normals (one per triangle: flat), ``displayColor`` per vertex
(each tile's colour, indexed), the per-vertex int primvar ``tileId`` (the tile of
each vertex, as glTF's _FEATURE_ID_0), and the per-tile properties as indexed
uniform primvars ``tileAltitude``, ``tileLand`` and ``tileBiome`` (one value per
tile, each triangle indexing its tile's), so a USD reader needs no other file.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from ..scene import Role, Scene
from .usd import _PXR_LOCK, ROLE_KEY, _import_pxr, _layer_data, _stage_metadata


def tiles_layer(scene: Scene, name: str) -> bytes:
    """The bytes of tiles.usda or tiles.usdc (``name``'s suffix) of ``scene.tiles``."""
    assert scene.tiles is not None
    with _PXR_LOCK:
        _import_pxr()
        from pxr import Kind, Sdf, Usd, UsdGeom, Vt

        tiles = scene.tiles
        with tempfile.TemporaryDirectory(prefix="planetbake-tiles-") as tmp:
            path = Path(tmp) / name
            stage = Usd.Stage.CreateNew(str(path))
            root = UsdGeom.Xform.Define(stage, "/Tiles")
            prim = root.GetPrim()
            _stage_metadata(stage, prim.GetName())
            stage.GetRootLayer().customLayerData = _layer_data(scene)
            Usd.ModelAPI(prim).SetKind(Kind.Tokens.component)
            prim.SetCustomDataByKey(ROLE_KEY, str(Role.TILES))
            prim.SetCustomDataByKey("planetbake:tileCount", int(tiles.tiling.count))
            prim.SetCustomDataByKey("planetbake:level", int(tiles.tiling.level))
            geom = UsdGeom.Mesh.Define(stage, "/Tiles/Mesh")
            geom.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
            points = Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(tiles.positions, np.float32))
            geom.CreatePointsAttr(points)
            tri = np.ascontiguousarray(tiles.triangles, np.int32)
            geom.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(tri), 3, np.int32)))
            geom.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(tri.reshape(-1)))
            geom.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(tiles.normals)))
            geom.SetNormalsInterpolation(UsdGeom.Tokens.uniform)  # one per triangle: flat
            geom.CreateExtentAttr(UsdGeom.PointBased.ComputeExtent(points))
            colors = np.clip(tiles.colors, 0.0, 1.0).astype(np.float32)
            # Each tile's colour once, indexed by vertex (a repeated value is indexed).
            color = geom.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex)
            color.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(colors)))
            color.SetIndices(Vt.IntArray.FromNumpy(tiles.vertex_tile.astype(np.int32)))
            api = UsdGeom.PrimvarsAPI(geom)
            owner = tiles.vertex_tile.astype(np.int32)
            ids = api.CreatePrimvar("tileId", Sdf.ValueTypeNames.IntArray, UsdGeom.Tokens.vertex)
            ids.Set(Vt.IntArray.FromNumpy(owner))
            face_tile = owner[tri[:, 0]]  # every triangle's vertices are its tile's
            per_tile = {
                "tileAltitude": (
                    Sdf.ValueTypeNames.FloatArray,
                    Vt.FloatArray,
                    tiles.altitude.astype(np.float32),
                ),
                "tileLand": (Sdf.ValueTypeNames.IntArray, Vt.IntArray, tiles.land.astype(np.int32)),
            }
            if tiles.biome is not None:
                per_tile["tileBiome"] = (
                    Sdf.ValueTypeNames.IntArray,
                    Vt.IntArray,
                    tiles.biome.astype(np.int32),
                )
            for key, (kind, array, values) in per_tile.items():
                primvar = api.CreatePrimvar(key, kind, UsdGeom.Tokens.uniform)
                primvar.Set(array.FromNumpy(np.ascontiguousarray(values)))
                primvar.SetIndices(Vt.IntArray.FromNumpy(face_tile))
            if tiles.biome is not None and tiles.biome_names is not None:
                attr = api.GetPrimvar("tileBiome").GetAttr()
                attr.SetCustomDataByKey("biomes", Vt.StringArray(list(tiles.biome_names)))
            stage.GetRootLayer().Save()
            return path.read_bytes()
