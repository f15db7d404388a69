"""What the tests share that is not a fixture (the fixtures are conftest.py's).

The command line and files: ``run_cli`` (the CLI in-process), ``tree`` (a folder's
files), ``run_node`` (a Node script's JSON report lines), ``ROOT``, ``VALIDATOR``
and ``MATRIX_LOD``.

Tiny synthetic scenes and one write-read round trip per writer (meshio's
tests/helpers.py): ``write_read(fmt, scene, folder)`` writes ``scene`` with the
``fmt`` writer, reads the files back (planetbake's glTF reader, usd-core for USD)
and returns what they hold in one neutral form, :class:`ReadBack`;
``expected(scene)`` is the same form computed from the Scene, so a test is
``assert_same(...)``.

The neutral form is per face corner, so an indexed mesh, a soup and USD's
"uniform"/"faceVarying" primvars compare equal when they draw the same
triangles; uvs are in glTF's convention (v down the image) whatever the file.
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from click.testing import CliRunner

from planetbake.cli import main
from planetbake.geometry.icosphere import icosphere
from planetbake.geometry.mesh import TriMesh, face_normals, make_mesh
from planetbake.materials import Material
from planetbake.scene import Instancer, MeshNode, Role, Scene, make_instancer
from planetbake.writers import write

# --- the command line and files ------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]
VALIDATOR = ROOT / "tools" / "gltf_validate.mjs"


def run_cli(*args: str):
    """Invoke the CLI in-process; returns click's Result (exit_code, stdout, stderr)."""
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def tree(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` by relative path (hidden ones included)."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def run_node(script: Path, paths: list[Path], *, what: str, exit_zero: bool = True) -> list[dict]:
    """Run the Node ``script`` on ``paths``: its JSON report lines, one per file in order.

    The scripts (tools/gltf_validate.mjs, tests/js/load_gltf.mjs) print one JSON
    line per file; fewer lines, or (``exit_zero``) a non-zero exit, fail the test
    with Node's stderr. The validator exits 1 for a file with errors, which the
    tests of invalid files read from its reports."""
    proc = subprocess.run(
        ["node", str(script), *map(str, paths)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    reports = [json.loads(line) for line in proc.stdout.splitlines() if line.strip()]
    assert (proc.returncode == 0 or not exit_zero) and len(reports) == len(paths), (
        f"{what} failed: {proc.stderr[-2000:]}"
    )
    return reports


# The level every bake of the target matrix uses (tests/test_targets.py, tests/test_threejs.py):
# low enough that 6 presets x 6 targets bake in about a minute on 2 cores.
MATRIX_LOD = 3


# --- synthetic scenes and round trips -------------------------------------------

FORMATS = ("glb", "gltf", "usdc", "usda", "usdz")

# The runs a USD layer's check lists, in order (planetbake.check.usd.check_usd).
USD_RUNS = ["usd.open", "usd.validators", "usd.geometry", "usd.layout", "usd.water"]
# USD stores orientations as half floats (quath): 11 bits of mantissa.
HALF = 2e-3


@dataclass(frozen=True, eq=False)
class ReadMesh:
    """One LOD as drawn: (3 m, 3) float32 corner positions, normals and colours
    (None without colours), (3 m, 2) float32 corner uvs (v down; None without)."""

    positions: np.ndarray
    normals: np.ndarray
    colors: np.ndarray | None
    uvs: np.ndarray | None


@dataclass(frozen=True, eq=False)
class ReadBack:
    """meshes: node name -> its LOD chain, LOD0 first; instances: (instancer,
    prototype name) -> (positions (k, 3), rotations (k, 4) xyzw, scales (k, 3))
    of that prototype's instances, in instance order."""

    meshes: dict[str, list[ReadMesh]]
    instances: dict[tuple[str, str], tuple[np.ndarray, np.ndarray, np.ndarray]]


# --- tiny scenes ----------------------------------------------------------------


def cube(size: float = 1.0) -> TriMesh:
    """An indexed cube, 4 vertices per side (24, sharp normals), colours from the
    positions and one uv square per side: (24, 3) float32, 12 faces."""
    quads, normals = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            u, v = np.roll(np.eye(3), 1, axis=0)[axis], np.roll(np.eye(3), 2, axis=0)[axis]
            if sign < 0:
                u = -u
            centre = n * 0.5
            quads.append(
                [
                    centre - u / 2 - v / 2,
                    centre + u / 2 - v / 2,
                    centre + u / 2 + v / 2,
                    centre - u / 2 + v / 2,
                ]
            )
            normals.append(np.tile(n, (4, 1)))
    positions = np.array(quads).reshape(-1, 3) * size
    base = np.arange(6)[:, None] * 4
    faces = (base[:, None, :] + np.array([[0, 1, 2], [0, 2, 3]])[None]).reshape(-1, 3)
    # Counter-clockwise seen from outside, as glTF and USD's default orientation want.
    tri = positions[faces]
    outward = np.einsum("ij,ij->i", face_normals(positions, faces), tri.mean(axis=1)) > 0
    faces[~outward] = faces[~outward][:, ::-1]
    colors = (positions / size + 0.5) * 0.8 + 0.1
    side = np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]])
    uvs = (np.tile(side, (6, 1)) + np.repeat(np.arange(6), 4)[:, None] * [1.0, 0.0]) / [6.0, 1.0]
    return make_mesh(positions, np.concatenate(normals), colors, faces, uvs)


def sphere(level: int, radius: float = 1.0) -> TriMesh:
    """An indexed icosphere, smooth normals, colours by height (y), all in [0, 1]
    (the validator refuses linear COLOR_0 outside it)."""
    s = icosphere(level)
    v = np.asarray(s.vertices, dtype=np.float64)
    colors = np.stack([0.2 + 0.3 * (v[:, 1] + 1), np.full(len(v), 0.5), 0.7 - 0.2 * v[:, 1]], 1)
    return make_mesh(v * radius, v, colors, np.asarray(s.faces))


def materials() -> dict[str, Material]:
    return {
        "ground": Material("ground", diffuse=(0.4, 0.5, 0.3), vertex_colors=True),
        "stone": Material("stone", diffuse=(0.5, 0.5, 0.5), shininess=40.0),
    }


def two_lod_sphere() -> MeshNode:
    """A planet node with LOD0 at level 2 and LOD1 at level 1."""
    return MeshNode(
        "planet",
        sphere(2),
        "ground",
        lods=(sphere(1),),
        coverage=(0.5, 0.0),
        levels=(2, 1),
        role=Role.PLANET,
    )


def instancer(name: str = "rocks", role: Role = Role.GROUND) -> Instancer:
    """Five copies of two cube prototypes on the unit sphere, rotated and scaled."""
    protos = (MeshNode("stone_a", cube(0.05), "stone"), MeshNode("stone_b", cube(0.08), "stone"))
    dirs = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0.6, 0.8, 0]], np.float64)
    angle = np.linspace(0.0, 2.0, len(dirs))
    rotations = np.stack(
        [np.zeros_like(angle), np.sin(angle / 2), np.zeros_like(angle), np.cos(angle / 2)], axis=1
    )
    scales = np.linspace(0.5, 1.5, len(dirs))[:, None] * np.ones((1, 3))
    return make_instancer(name, protos, np.array([0, 1, 0, 1, 1]), dirs, rotations, scales, role)


def cube_scene() -> Scene:
    """One coloured, uv-mapped cube."""
    return Scene("box", (MeshNode("cube", cube(), "ground"),), materials())


def planet_scene(instancing: str = "gpu") -> Scene:
    """A two-LOD sphere, a cube and one instancer of two prototypes."""
    nodes = (two_lod_sphere(), MeshNode("cube", cube(0.3), "ground"))
    scene = Scene("tiny", nodes, materials(), {"seed": 1}, (), (instancer(),))
    return scene.with_target(instancing=instancing)


SCENES = {"cube": cube_scene, "planet": planet_scene}


# --- expected values --------------------------------------------------------------


def _corners(mesh: TriMesh, values: np.ndarray | None) -> np.ndarray | None:
    if values is None:
        return None
    values = np.asarray(values, dtype=np.float32)
    return values if mesh.indices is None else values[mesh.indices.reshape(-1)]


def read_mesh(mesh: TriMesh) -> ReadMesh:
    """A Scene mesh in the neutral per-corner form."""
    return ReadMesh(
        *(_corners(mesh, a) for a in (mesh.positions, mesh.normals, mesh.colors, mesh.uvs))
    )  # type: ignore[arg-type]


def expected(scene: Scene) -> ReadBack:
    """What any writer's files of ``scene`` should read back as."""
    meshes = {n.name: [read_mesh(m) for m in n.chain] for n in scene.nodes}
    instances = {}
    for inst in scene.instancers:
        for k, proto in enumerate(inst.prototypes):
            sel = inst.proto_indices == k
            instances[(inst.name, proto.name)] = (
                inst.positions[sel],
                inst.rotations[sel],
                inst.scales[sel],
            )
    return ReadBack(meshes, instances)


def assert_same(got: ReadBack, want: ReadBack, rotation_atol: float = 0.0) -> None:
    """Equal meshes (exact float32), equal instance positions and scales, rotations
    within ``rotation_atol`` (up to sign: q and -q are one rotation)."""
    assert list(got.meshes) == list(want.meshes)
    for name, chain in want.meshes.items():
        assert len(got.meshes[name]) == len(chain), name
        for lod, (g, w) in enumerate(zip(got.meshes[name], chain, strict=True)):
            for field in ("positions", "normals", "colors", "uvs"):
                a, b = getattr(g, field), getattr(w, field)
                assert (a is None) == (b is None), (name, lod, field)
                if b is not None:
                    assert a.shape == b.shape, (name, lod, field)
                    assert np.array_equal(a, b), (name, lod, field)
    assert sorted(got.instances) == sorted(want.instances)
    for key, (pos, rot, scale) in want.instances.items():
        gpos, grot, gscale = got.instances[key]
        assert np.array_equal(gpos, pos), key
        assert np.array_equal(gscale, scale), key
        sign = np.where(np.einsum("ij,ij->i", grot, rot) < 0, -1.0, 1.0)[:, None]
        assert np.allclose(grot * sign, rot, rtol=0, atol=rotation_atol), key


# --- reading back -----------------------------------------------------------------


def save(files: dict[str, bytes], folder: Path) -> Path:
    """Write ``files`` below ``folder``; returns the main file (the one at the top)."""
    for name, data in files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(data)
    (main,) = [n for n in files if "/" not in n and not n.endswith(".bin")]
    return folder / main


def read_gltf(path: Path) -> ReadBack:
    """A .glb or .gltf read with planetbake.gltf (document, accessors)."""
    from planetbake.gltf.accessors import read_accessor
    from planetbake.gltf.document import load
    from planetbake.gltf.graph import lod_groups
    from planetbake.gltf.walk import instances, primitive_arrays

    gf = load(path)
    doc = gf.doc
    meshes: dict[str, list[ReadMesh]] = {}
    found: dict[tuple[str, str], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def mesh_of(node: dict) -> ReadMesh:
        arrays = primitive_arrays(gf, node["mesh"], 0)
        attrs = doc["meshes"][node["mesh"]]["primitives"][0]["attributes"]
        uvs = read_accessor(gf, attrs["TEXCOORD_0"]) if "TEXCOORD_0" in attrs else None
        idx = arrays["indices"]

        def at(a):
            if a is None:
                return None
            a = np.asarray(a, dtype=np.float32)
            return a if idx is None else a[idx.reshape(-1)]

        return ReadMesh(
            at(arrays["positions"]), at(arrays["normals"]), at(arrays["colors"]), at(uvs)
        )

    # LOD chains by the levels the walk finds (any target's layout), named by the group.
    groups = {g.node: g.levels for g in lod_groups(doc)}
    for root in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        node = doc["nodes"][root]
        if root in groups or "mesh" in node:
            chain = [doc["nodes"][i] for i in groups.get(root, (root,))]
            meshes[node["name"]] = [mesh_of(n) for n in chain]
            continue
        for child in node.get("children", []):
            inst = instances(gf, child)
            cnode = doc["nodes"][child]
            proto = doc["meshes"][cnode["mesh"]]["name"]
            if inst is None:  # plain nodes: one per instance
                t = np.array([cnode.get("translation", [0, 0, 0])], np.float32)
                r = np.array([cnode.get("rotation", [0, 0, 0, 1])], np.float32)
                s = np.array([cnode.get("scale", [1, 1, 1])], np.float32)
                old = found.get((node["name"], proto))
                if old is not None:
                    t, r, s = (np.concatenate([a, b]) for a, b in zip(old, (t, r, s), strict=True))
                found[(node["name"], proto)] = (t, r, s)
            else:
                found[(node["name"], proto)] = (inst.positions, inst.rotations, inst.scales)
    return ReadBack(meshes, found)


def _per_corner(values: np.ndarray, interpolation: str, indices: np.ndarray) -> np.ndarray:
    spread = {
        "constant": np.zeros(len(indices), dtype=np.int64),
        "uniform": np.arange(len(indices)) // 3,
        "vertex": indices,
        "varying": indices,
        "faceVarying": np.arange(len(indices)),
    }[interpolation]
    return np.asarray(values, dtype=np.float32)[spread]


def _usd_mesh(prim) -> ReadMesh:
    from pxr import UsdGeom

    geom = UsdGeom.Mesh(prim)
    points = np.asarray(geom.GetPointsAttr().Get(), dtype=np.float32)
    indices = np.asarray(geom.GetFaceVertexIndicesAttr().Get(), dtype=np.int64)
    normals = _per_corner(geom.GetNormalsAttr().Get(), geom.GetNormalsInterpolation(), indices)
    color = geom.GetDisplayColorPrimvar()
    colors = None
    if color.GetInterpolation() != "constant":  # constant: the material's colour, no COLOR_0
        colors = _per_corner(color.ComputeFlattened(), color.GetInterpolation(), indices)
    st = UsdGeom.PrimvarsAPI(geom).GetPrimvar("st")
    uvs = None
    if st and st.HasAuthoredValue():
        uvs = _per_corner(st.ComputeFlattened(), st.GetInterpolation(), indices).copy()
        uvs[:, 1] = np.float32(1.0) - uvs[:, 1]  # USD's t up the image, glTF's v down
    return ReadMesh(points[indices], normals, colors, uvs)


def read_usd(path: Path) -> ReadBack:
    """A .usda, .usdc or .usdz main layer read with usd-core, every LOD variant."""
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    meshes: dict[str, list[ReadMesh]] = {}
    found: dict[tuple[str, str], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    for prim in stage.GetDefaultPrim().GetChildren():
        if prim.IsA(UsdGeom.PointInstancer):
            inst = UsdGeom.PointInstancer(prim)
            protos = [t.name for t in inst.GetPrototypesRel().GetTargets()]
            idx = np.asarray(inst.GetProtoIndicesAttr().Get())
            pos = np.asarray(inst.GetPositionsAttr().Get(), dtype=np.float32)
            rot = np.asarray(inst.GetOrientationsAttr().Get(), dtype=np.float32)  # (x, y, z, w)
            scale = np.asarray(inst.GetScalesAttr().Get(), dtype=np.float32)
            for k, name in enumerate(protos):
                sel = idx == k
                found[(prim.GetName(), name)] = (pos[sel], rot[sel], scale[sel])
            continue
        vsets = prim.GetVariantSets()
        if not vsets.HasVariantSet("lod"):
            meshes[prim.GetName()] = [_usd_mesh(prim.GetPrimAtPath("Geom/mesh"))]
            continue
        vset = vsets.GetVariantSet("lod")
        chain = []
        for name in sorted(vset.GetVariantNames(), key=lambda n: int(n[3:])):
            with Usd.EditContext(stage, stage.GetSessionLayer()):
                vset.SetVariantSelection(name)
            chain.append(_usd_mesh(prim.GetPrimAtPath("Geom/mesh")))
        meshes[prim.GetName()] = chain
    return ReadBack(meshes, found)


def write_read(fmt: str, scene: Scene, folder: Path) -> ReadBack:
    """Write ``scene`` as ``fmt`` below ``folder`` and read the files back."""
    main = save(write(fmt, scene, "tiny"), folder)
    return read_gltf(main) if fmt in ("glb", "gltf") else read_usd(main)
