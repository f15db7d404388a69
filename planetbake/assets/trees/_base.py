"""What every tree species shares: the tree skeleton, canopy blobs, the registry entry.

A species is a module with a frozen params dataclass, ``skeleton(params,
rng) -> TreeSkeleton`` (all the randomness) and ``mesh(skeleton, params) ->
TriMesh`` (none), registered as one ``Species`` (``register`` below, the registry ``SPECIES``).
Colour variation on trees comes from a noise field over the surface keyed by
the skeleton's permutation, so it too is part of the shape, not of the
tessellation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ...geometry.mesh import TriMesh
from ...noise.perlin import perlin3
from .._common import Part, RngLike, as_rng, part, unit_sphere
from ..branching import Skeleton, empty_skeleton, mesh_tubes
from ..lod import DEFAULT_RATIOS, lod_chain

# LODs hold the base: the faces in the lowest 2 % of the height are simplified
# apart, their rim fixed (``lod.simplify(keep_base=...)``).
BASE = 0.02


@dataclass(frozen=True, eq=False)
class Blobs:
    """Jittered icosphere canopy blobs.

    centers: (k, 3) float64, local units. radii: (k, 3) float64 semi-axes.
    offsets: (k, 3) float64, where each blob samples the jitter noise field.
    tint: (k,) float64 brightness factor of each blob's colour.
    """

    centers: np.ndarray
    radii: np.ndarray
    offsets: np.ndarray
    tint: np.ndarray

    @property
    def count(self) -> int:
        return int(self.centers.shape[0])

    def scaled(self, factor: float) -> Blobs:
        return replace(self, centers=self.centers * factor, radii=self.radii * factor)


def no_blobs() -> Blobs:
    return Blobs(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))


def make_blobs(
    centers: np.ndarray,
    radius: np.ndarray,
    rng: np.random.Generator,
    squash: tuple[float, float] = (0.7, 0.9),
    tint: float = 0.12,
) -> Blobs:
    """Blobs at ``centers`` (k, 3) with base ``radius`` (k,), squashed vertically."""
    k = int(centers.shape[0])
    sq = rng.uniform(squash[0], squash[1], size=k)
    radii = radius[:, None] * np.stack([np.ones(k), sq, np.ones(k)], axis=1)
    offsets = rng.uniform(0.0, 64.0, size=(k, 3))
    shade = 1.0 + tint * rng.uniform(-1.0, 1.0, size=k)
    return Blobs(np.asarray(centers, dtype=np.float64), radii, offsets, shade)


@dataclass(frozen=True, eq=False)
class TreeSkeleton:
    """Everything random about one tree, before meshing.

    wood: branches meshed as round tubes. foliage: segments meshed in the
    species' own way (stacked cones, flat fronds), possibly empty.
    blobs: canopy blobs, possibly empty. perm: (256,) int64 permutation of
    the noise field that jitters blobs and colours. twist: (foliage
    branches,) float64 radians each foliage tube's rings turn about its axis.
    """

    wood: Skeleton
    foliage: Skeleton
    blobs: Blobs
    perm: np.ndarray
    twist: np.ndarray

    def scaled(self, factor: float) -> TreeSkeleton:
        return replace(
            self,
            wood=self.wood.scaled(factor),
            foliage=self.foliage.scaled(factor),
            blobs=self.blobs.scaled(factor),
        )

    def top(self) -> float:
        """Height of the highest point (tubes, cone tips, blob tops), local units."""
        t = max(self.wood.top(), self.foliage.top())
        if self.blobs.count:
            t = max(t, float((self.blobs.centers[:, 1] + self.blobs.radii[:, 1]).max()))
        return t

    def normalized(self, height: float = 1.0) -> TreeSkeleton:
        """Scaled about the base so that ``top()`` equals ``height``."""
        return self.scaled(height / self.top())


def tree_skeleton(
    wood: Skeleton,
    rng: np.random.Generator,
    foliage: Skeleton | None = None,
    blobs: Blobs | None = None,
    twist: np.ndarray | None = None,
) -> TreeSkeleton:
    """A TreeSkeleton normalised to height 1; draws the noise permutation from ``rng``."""
    perm = rng.permutation(256).astype(np.int64)
    foliage = empty_skeleton() if foliage is None else foliage
    if twist is None:
        twist = np.zeros(np.unique(foliage.branch).size)
    skel = TreeSkeleton(wood, foliage, blobs or no_blobs(), perm, np.asarray(twist, np.float64))
    return skel.normalized()


def mesh_blobs(
    blobs: Blobs, level: int, amplitude: float, frequency: float, perm: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All blobs as icospheres of ``level`` (0: 20, 1: 80 faces), radially jittered.

    The jitter samples one noise field at the unit directions (times
    ``frequency``, plus each blob's offset), so blobs at level 0 and 1 have
    the same lumps. Vertices below the ground plane y = 0 are clamped onto it
    (flat-bottomed blobs, nothing under the base). Returns (vertices (V, 3),
    faces (F, 3) int64, face_blob (F,) int64).
    """
    sv, sf = unit_sphere(level)
    k = blobs.count
    if k == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
    samples = (sv[None] * frequency + blobs.offsets[:, None]).reshape(-1, 3)
    bump = 1.0 + amplitude * perlin3(samples, perm).reshape(k, -1)
    verts = blobs.centers[:, None] + blobs.radii[:, None] * sv[None] * bump[..., None]
    verts[..., 1] = np.maximum(verts[..., 1], 0.0)
    faces = (sf[None] + (np.arange(k) * sv.shape[0])[:, None, None]).reshape(-1, 3)
    return verts.reshape(-1, 3), faces, np.repeat(np.arange(k), sf.shape[0])


def noise_tint(
    vertices: np.ndarray, faces: np.ndarray, perm: np.ndarray, amount: float, frequency: float
) -> np.ndarray:
    """Per-face brightness factors (F,) in 1 +- amount from noise at face centroids."""
    if faces.shape[0] == 0 or amount == 0.0:
        return np.ones(faces.shape[0])
    centroid = vertices[faces].mean(axis=1)
    return 1.0 + amount * np.clip(perlin3(centroid * frequency + 101.3, perm), -1.0, 1.0)


def wood_part(
    skel: TreeSkeleton,
    sides: tuple[int, ...],
    color: tuple[float, float, float],
    tint: float = 0.08,
    **tube_options: Any,
) -> list[Part]:
    """The wood tubes, one mesh_tubes call per level (sides per level), trunk foot flat."""
    out = []
    w = skel.wood
    for level in np.unique(w.level):
        sel = w.level == level
        sub = Skeleton(**{k: getattr(w, k)[sel] for k in Skeleton.__dataclass_fields__})
        side = sides[min(int(level), len(sides) - 1)]
        v, f, _ = mesh_tubes(sub, side, flat_base=bool(level == 0), **tube_options)
        shade = noise_tint(v, f, skel.perm, tint, 9.0)
        out.append(part(v, f, np.asarray(color)[None] * shade[:, None]))
    return out


def blob_part(
    skel: TreeSkeleton,
    level: int,
    color: tuple[float, float, float],
    amplitude: float = 0.18,
    frequency: float = 1.3,
    tint: float = 0.06,
) -> Part:
    """The canopy blobs, coloured per blob (tint) and per face (noise)."""
    v, f, owner = mesh_blobs(skel.blobs, level, amplitude, frequency, skel.perm)
    shade = skel.blobs.tint[owner] * noise_tint(v, f, skel.perm, tint, 6.0)
    return part(v, f, np.asarray(color)[None] * shade[:, None])


@dataclass(frozen=True)
class Species:
    """A registered species: call it as ``species(params, rng) -> TriMesh``.

    name: registry key, also the random stream name for int seeds.
    params: the species' frozen params dataclass (its defaults are the species).
    skeleton: (params, Generator) -> TreeSkeleton, draws all the randomness.
    mesh: (TreeSkeleton, params) -> TriMesh, deterministic.
    foliage, bark: the names of the params' linear RGB fields that a layer's
    ``foliage`` and ``bark`` colours set (``coloured``); empty where the species has none.
    """

    name: str
    params: type
    skeleton: Callable[[Any, np.random.Generator], TreeSkeleton]
    mesh: Callable[[TreeSkeleton, Any], TriMesh]
    foliage: tuple[str, ...] = ()
    bark: tuple[str, ...] = ()

    def coloured(
        self,
        foliage: tuple[float, float, float] | None = None,
        bark: tuple[float, float, float] | None = None,
    ) -> Any:
        """The species' default params with its foliage and bark colours (linear RGB)
        replaced where given; None when neither is (the defaults, unchanged). The
        colours replace the built-in ones, they do not multiply them."""
        if foliage is None and bark is None:
            return None
        changes = {k: foliage for k in self.foliage if foliage is not None}
        changes.update({k: bark for k in self.bark if bark is not None})
        return replace(self.params(), **changes)

    def __call__(self, params: Any = None, rng: RngLike = 0, variant: int = 0) -> TriMesh:
        """The tree for ``params`` (None: defaults) from ``rng`` (Generator or seed).

        An int seed uses the stream ``generator(seed, name, variant)``.
        """
        p = self.params() if params is None else params
        return self.mesh(self.skeleton(p, as_rng(rng, self.name, variant)), p)

    def build_skeleton(
        self, params: Any = None, rng: RngLike = 0, variant: int = 0
    ) -> TreeSkeleton:
        """Only the skeleton (same stream as ``__call__``)."""
        p = self.params() if params is None else params
        return self.skeleton(p, as_rng(rng, self.name, variant))

    def lods(
        self,
        params: Any = None,
        rng: RngLike = 0,
        variant: int = 0,
        ratios: Sequence[float] = DEFAULT_RATIOS,
        min_faces: int = 48,
    ) -> tuple[TriMesh, ...]:
        """Levels of detail of one tree (LOD0 first): one skeleton, one mesh,
        simplified per ratio by ``lod.lod_chain`` with the base held
        (``keep_base`` 0.02) and at least ``min_faces`` faces per level.

        (Re-meshing the skeleton with fewer ring sides and lower blob levels
        was measured against this: its LODs strayed about twice as far from
        LOD0's surface, since it thins the trunk as much as the twigs.)
        """
        return lod_chain(self(params, rng, variant), ratios, keep_base=BASE, min_faces=min_faces)


SPECIES: dict[str, Species] = {}


def register(species: Species) -> Species:
    """Add ``species`` to ``SPECIES`` (its name must be new; it is also the asset kind)."""
    if species.name in SPECIES:
        raise ValueError(f"tree species {species.name!r} is already registered")
    SPECIES[species.name] = species
    return species
