"""The bake folder: which files a Scene becomes, its manifest, written through ``output``.

``render_jobs`` lists the writer calls of a bake (the main ``planet`` file of
every format, per-LOD files, standalone and prototype assets, collider files
where the target wants them), ``render_stream`` runs them (the formats side by
side) and ``manifest`` describes the result; ``write_outputs`` commits it all
atomically into ``OUT/<name>/`` with ``output.commit_folder`` and the rules of
what may be replaced there (``output.prepare``).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Generator
from concurrent.futures import ThreadPoolExecutor
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path

from . import __version__
from .errors import ResourceError
from .formats import per_part as per_part_formats
from .formats import tiles_files
from .output import _UNWRITABLE, MANIFEST, Staging, commit_folder, prepare, unwritable
from .parts import Payload, as_bytes
from .preset.model import Preset
from .scene import Collider, Scene
from .targets.colliders import naming
from .writers import prepare as prepare_writers
from .writers import write_parts
from .writers.maps import record as maps_record
from .writers.tiles import record as tiles_record

# The writer threads of render_stream, by name (tests look for them).
WRITER_THREADS = "planetbake-writer"


@dataclass(frozen=True)
class WriteResult:
    """Where a bake went: the folder and every file written, manifest last."""

    folder: Path
    files: tuple[str, ...]
    manifest: dict
    write_seconds: float = 0.0  # until the last file was on disk (rendering overlaps it)


Job = tuple[str, Scene, str]  # (format, scene, file stem)


def render_jobs(scene: Scene, preset: Preset) -> list[Job]:
    """The writer calls that make every output file of ``scene``, in order.

    The main ``planet`` file holds the whole scene (glTF: LODs through MSFT_lod;
    USD: a 'lod' variant set). With ``output.lod_files`` the glTF formats also
    write each LOD as its own ``planet_LOD<i>`` file, for engines without MSFT_lod.
    """
    planet = scene.node("planet")
    main = scene.subset(scene.nodes, scene.name, scene.instancers)  # not the standalone assets
    jobs: list[Job] = []
    target = scene.target
    placement = naming(target.colliders).placement
    # Every scene carries its nodes' and prototypes' colliders (Scene.subset; USD
    # authors them as guides); the glTF writer puts them in a scene only where the
    # target's naming says so, and in files of their own otherwise.
    per_part = per_part_formats(target.formats)
    for fmt in target.formats:
        jobs.append((fmt, main, "planet"))
        if target.lod_files and fmt in per_part:
            for i in range(len(planet.chain)):
                jobs.append((fmt, scene.lod_scene("planet", i), f"planet_LOD{i}"))
        for node in scene.standalone:
            jobs.append((fmt, scene.subset((node,), node.name), node.name))
        if fmt in per_part:
            # Each prototype on its own, LODs through MSFT_lod, for engines that
            # scatter themselves (USD already has a layer per asset in assets/).
            for proto in scene.prototypes():
                asset = scene.subset((proto,), proto.name)  # with its collider
                jobs.append((fmt, asset, f"assets/{proto.name}"))
            if placement == "files":
                # Files of their own, so that no viewer ignoring the naming draws them.
                for collider in scene.colliders:
                    jobs.append((fmt, collider_scene(scene, collider), collider_stem(collider)))
    if scene.maps is not None:
        jobs.append(("maps", scene, "maps"))  # every map file (formats.map_files)
    if scene.tiles is not None:
        jobs.append(("tiles", scene, "tiles"))  # formats.tiles_files
    return jobs


def collider_stem(collider: Collider) -> str:
    """The file stem of ``collider``'s own file (targets whose colliders go in files)."""
    return f"colliders/{collider.owner}"


def collider_scene(scene: Scene, collider: Collider) -> Scene:
    """A scene of ``collider`` alone (no drawn node, no material), for its own file."""
    return Scene(
        f"{collider.owner}_collider",
        (),
        {},
        scene.metadata,
        target=scene.target,
        colliders=(collider,),
    )


def render_stream(scene: Scene, preset: Preset) -> Generator[tuple[str, Payload], None, None]:
    """Every output file of ``scene`` as (relative path, bytes or Parts), as each is made.

    The formats run side by side: the one with the most writer calls (glTF,
    with its per-LOD and per-asset files) on this thread, file by file, the
    others on their own threads (usd-core serialises in C++ without the GIL).
    Every writer is a pure function of its scene, so the bytes do not depend
    on which finishes first. A consumer that writes and drops each file holds
    a few files in memory rather than the whole bake.
    """
    jobs = render_jobs(scene, preset)
    groups = list({fmt: [j for j in jobs if j[0] == fmt] for fmt, _, _ in jobs}.values())
    groups.sort(key=len, reverse=True)  # stable: ties keep the preset's order
    if not groups:
        return
    # Shared libraries load here, before any writer thread runs (writers.prepare).
    prepare_writers([fmt for fmt, _, _ in jobs], scene)
    workers = max(1, min(len(groups) - 1, (os.cpu_count() or 1) - 1))
    pool = ThreadPoolExecutor(workers, thread_name_prefix=WRITER_THREADS)
    try:
        others = [pool.submit(_write_group, g) for g in groups[1:]]
        for job in groups[0]:
            yield from _write(*job).items()
        for future in others:
            for files in future.result():
                yield from files.items()
    finally:
        # Also when the consumer stops early (a full disk, an interrupt) and closes
        # this stream: no queued writer starts, the running one ends here, now. Left
        # to the garbage collector, the pool would be shut down in whichever thread
        # collects it, at any point, once inside threading's own lock (a hang).
        pool.shutdown(wait=True, cancel_futures=True)


# What usd-core says (in an ErrorException, with no errno) when its temporary
# files in TMPDIR cannot be written.
_FULL_MESSAGES = ("No space left on device", "Disk quota exceeded", "File too large")


def _write_group(jobs: list[Job]) -> list[dict[str, Payload]]:
    """``_write`` for each job of ``jobs`` in order (one pool task)."""
    return [_write(*job) for job in jobs]


def _write(fmt: str, scene: Scene, stem: str) -> dict[str, Payload]:
    """``write_parts`` with a full TMPDIR (where the USD writers keep their layers while
    serialising) turned into a ResourceError (exit 2), one line."""
    try:
        return write_parts(fmt, scene, stem)
    except OSError as exc:
        if exc.errno in _UNWRITABLE:
            raise unwritable(tempfile.gettempdir(), exc) from None
        raise
    except Exception as exc:
        text = str(exc)
        for message in _FULL_MESSAGES:
            if message in text:
                raise ResourceError(
                    f"{tempfile.gettempdir()}: the {fmt} writer's temporary files (TMPDIR) "
                    f"cannot be written: {message.lower()}"
                ) from None
        raise


def render_files(scene: Scene, preset: Preset) -> dict[str, bytes]:
    """Every output file of ``scene`` as bytes, by relative path, sorted."""
    return {name: as_bytes(data) for name, data in sorted(render_stream(scene, preset))}


def manifest(scene: Scene, files: dict[str, tuple[int, str]]) -> dict:
    """The manifest: files with size and sha256 (``files``: path -> (bytes, sha256
    hex), listed sorted), counts per LOD and mesh, instancers, seed, and every
    collider (owner, pieces, faces, convex, tolerance in planet radii, the piece
    names the target gives them and, for targets that put them in files, the files),
    with ``output.maps`` the maps (``writers.maps.record``: files, faces and the
    altitudes of the height map's 0 and 65535), with ``output.tiles`` the tiles
    (``writers.tiles.record``: level, style, count, pentagons, topology digest, files), with a climate each biome's faces at
    LOD0 (in the order of the files' indices), and with rivers their count and total
    length (planet radii) and the lakes' count and area (planet radii squared).

    A pure function of the scene and the bytes: two bakes of one preset and seed
    give the same manifest bytes (stage timings go to ``--json`` and stderr)."""
    planet = scene.node("planet")
    lods = [
        {"lod": i, "level": level, "vertices": m.vertex_count, "faces": m.face_count}
        for i, (level, m) in enumerate(zip(planet.levels, planet.chain, strict=True))
    ]
    meshes = [
        {"node": n.name, "vertices": n.mesh.vertex_count, "faces": n.mesh.face_count}
        for n in (*scene.nodes, *scene.standalone)
    ]
    instancers = [
        {"name": i.name, "instances": i.count, "prototypes": [p.name for p in i.prototypes]}
        for i in scene.instancers
    ]
    scheme = naming(scene.target.colliders)
    gltf = per_part_formats(scene.target.formats)
    colliders = [
        {
            "owner": c.owner,
            "pieces": len(c.pieces),
            "faces": sum(p.face_count for p in c.pieces),
            "convex": c.convex,
            "tolerance": c.tolerance,
            "names": scheme.names(c.owner, len(c.pieces), c.convex),
            "files": [f"{collider_stem(c)}.{fmt}" for fmt in gltf]
            if scheme.placement == "files"
            else [],
        }
        for c in scene.colliders
    ]
    extra = {"maps": maps_record(scene.maps)} if scene.maps is not None else {}
    if scene.tiles is not None:  # only with output.tiles: other manifests keep their bytes
        extra["tiles"] = {
            **tiles_record(scene.tiles),
            "files": tiles_files(scene.target.formats),
        }
    out = {
        "generator": f"planetbake {__version__}",
        "preset": scene.name,
        "seed": scene.metadata.get("seed"),
        "target": scene.target.record(),
        "instancers": instancers,
        "files": [
            {"path": name, "bytes": size, "sha256": digest}
            for name, (size, digest) in sorted(files.items())
        ],
        "lods": lods,
        "meshes": meshes,
        "colliders": colliders,
        **extra,
    }
    if scene.biomes is not None:  # only with a climate: other manifests keep their bytes
        counts = scene.biomes.face_counts(planet.levels[0])
        out["biomes"] = [
            {"index": i, "name": name, "faces": counts[name]}
            for i, name in enumerate(scene.biomes.names)
        ]
    if scene.water is not None:  # only with rivers: other manifests keep their bytes
        w = scene.water
        out["rivers"] = {"count": w.rivers, "length": w.length}
        out["lakes"] = {"count": w.lakes, "area": w.area}
    return out


def bake_inputs(preset: Preset, preset_file: str | Path | None = None) -> tuple[Path, ...]:
    """The files a bake of ``preset`` reads: the preset file (when given), its textures
    and its terrain maps (``kind: map``)."""
    paths = [Path(preset_file)] if preset_file else []
    folder = preset.source_dir or Path.cwd()
    paths += [folder / decl.texture for decl in preset.materials.values() if decl.texture]
    paths += [folder / layer.path for layer in preset.terrain.layers if layer.path]
    return tuple(paths)


def write_outputs(
    scene: Scene,
    preset: Preset,
    out_root: str | Path | Staging,
    timings: dict[str, float] | None = None,
) -> WriteResult:
    """Write every file of ``scene`` and its manifest to ``out_root/<preset name>/``.

    out_root: the root folder, or the ``Staging`` that ``prepare`` made for
    this bake. ``timings`` is not written (the manifest is a function of the
    bake's bytes); it is accepted for callers of earlier versions.
    """
    import time

    del timings
    if isinstance(out_root, Staging):
        staging = out_root
    else:
        staging = prepare(out_root, scene.name, bake_inputs(preset))
    made: dict = {}

    def finish(records: dict[str, tuple[int, str]]) -> dict[str, bytes]:
        # Rendering and writing overlap: "write" is the time until the last file is on disk.
        made["seconds"] = time.perf_counter() - t0
        made["manifest"] = manifest(scene, records)
        return {MANIFEST: json.dumps(made["manifest"], indent=2).encode() + b"\n"}

    t0 = time.perf_counter()
    with closing(render_stream(scene, preset)) as stream:  # closed here if the commit fails
        records = commit_folder(stream, staging, finish)
    names = sorted(n for n in records if n != MANIFEST)
    return WriteResult(staging.target, (*names, MANIFEST), made["manifest"], made["seconds"])
