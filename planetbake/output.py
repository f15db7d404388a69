"""The one place that touches the file system: files of a Scene, atomically.

A bake's files are first written into a hidden temporary folder beside the
target, then swapped in with renames; a failure or an interrupt removes the
temporary folder and leaves the previous good output as it was.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from . import __version__
from .errors import BakeError, ResourceError
from .preset.model import Preset
from .scene import Scene
from .writers import write

MANIFEST = "manifest.json"
PER_LOD_FORMATS = ("glb", "gltf")  # USD carries its LODs as variants


@dataclass(frozen=True)
class WriteResult:
    """Where a bake went: the folder and every file written, manifest last."""

    folder: Path
    files: tuple[str, ...]
    manifest: dict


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
    for fmt in preset.output.formats:
        jobs.append((fmt, main, "planet"))
        if preset.output.lod_files and fmt in PER_LOD_FORMATS:
            for i in range(len(planet.chain)):
                jobs.append((fmt, scene.lod_scene("planet", i), f"planet_LOD{i}"))
        for node in scene.standalone:
            jobs.append((fmt, scene.subset((node,), node.name), node.name))
        if fmt in PER_LOD_FORMATS:
            # Each prototype on its own, LODs through MSFT_lod, for engines that
            # scatter themselves (USD already has a layer per asset in assets/).
            for proto in scene.prototypes():
                jobs.append((fmt, scene.subset((proto,), proto.name), f"assets/{proto.name}"))
    return jobs


def render_stream(scene: Scene, preset: Preset) -> Iterator[tuple[str, bytes]]:
    """Every output file of ``scene`` as (relative path, bytes), as each is made.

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
    workers = max(1, min(len(groups) - 1, (os.cpu_count() or 1) - 1))
    with ThreadPoolExecutor(workers) as pool:
        others = [pool.submit(lambda g=g: [write(*job) for job in g]) for g in groups[1:]]
        for job in groups[0]:
            yield from write(*job).items()
        for future in others:
            for files in future.result():
                yield from files.items()


def render_files(scene: Scene, preset: Preset) -> dict[str, bytes]:
    """Every output file of ``scene`` as bytes, by relative path, sorted."""
    return dict(sorted(render_stream(scene, preset)))


def manifest(scene: Scene, files: dict[str, tuple[int, str]], timings: dict[str, float]) -> dict:
    """The manifest: files with size and sha256 (``files``: path -> (bytes, sha256
    hex), listed sorted), counts per LOD, seed, stage timings."""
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
    return {
        "generator": f"planetbake {__version__}",
        "preset": scene.name,
        "seed": scene.metadata.get("seed"),
        "instancers": instancers,
        "files": [
            {"path": name, "bytes": size, "sha256": digest}
            for name, (size, digest) in sorted(files.items())
        ],
        "lods": lods,
        "meshes": meshes,
        "timings": {k: round(v, 4) for k, v in timings.items()},
    }


def _write_synced(path: Path, data: bytes) -> tuple[int, str]:
    """Write, flush and fsync ``data`` to ``path``; its (size, sha256 hex)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    return len(data), hashlib.sha256(data).hexdigest()


def check_output_root(out_root: str | Path) -> Path:
    """The output root as a Path, or ResourceError if it cannot be written.

    Called before baking so that an unwritable ``-o`` costs no work.
    """
    root = Path(out_root)
    probe = root
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise ResourceError(f"{out_root}: output path is not a folder ({probe} is a file)")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ResourceError(f"{out_root}: output folder cannot be written ({probe} is read-only)")
    return root


Finish = Callable[[dict[str, tuple[int, str]]], dict[str, bytes]]


def commit_folder(
    files: Iterable[tuple[str, bytes]] | dict[str, bytes],
    target: Path,
    finish: Finish | None = None,
) -> dict[str, tuple[int, str]]:
    """Write ``files`` into ``target`` atomically (temporary folder, then renames).

    files: (relative path, bytes) pairs, or a dict of them; each is written,
    synced and hashed on a thread as it arrives and then dropped, so a stream
    of files never has to be in memory at once. finish: called with every
    file's (size, sha256) once all are written, returns the last files (the
    manifest). Returns (size, sha256) by path, the last files included.
    """
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResourceError(f"{parent}: cannot create output folder: {exc.strerror}") from None
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=parent))
    except OSError as exc:
        raise ResourceError(f"{parent}: cannot write output: {exc.strerror}") from None
    old: Path | None = None
    records: dict[str, tuple[int, str]] = {}
    try:
        pairs = files.items() if isinstance(files, dict) else files
        # Written on threads (file writes and hashlib release the GIL): about
        # twice as fast on two cores. At most ``workers`` writes wait, so memory
        # holds a few files; the first failure (or interrupt) is raised here.
        workers = max(1, min(os.cpu_count() or 1, 4))
        with ThreadPoolExecutor(workers) as pool:
            pending: dict[str, Future] = {}
            try:
                for name, data in pairs:
                    if name in records or name in pending:
                        raise ValueError(f"{name}: written twice")
                    pending[name] = pool.submit(_write_synced, tmp / name, data)
                    del data
                    while len(pending) > workers:
                        first = next(iter(pending))
                        records[first] = pending.pop(first).result()
                for name, future in pending.items():
                    records[name] = future.result()
            except BaseException:
                pool.shutdown(cancel_futures=True)  # the files not started stay unwritten
                raise
        for name, data in (finish(dict(records)) if finish is not None else {}).items():
            records[name] = _write_synced(tmp / name, data)
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=parent))
            os.rename(target, old / "previous")
        os.rename(tmp, target)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None and (old / "previous").exists() and not target.exists():
            os.rename(old / "previous", target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        if isinstance(exc, OSError):
            raise BakeError(f"{target}: writing failed: {exc.strerror or exc}") from exc
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return records


def write_outputs(
    scene: Scene, preset: Preset, out_root: str | Path, timings: dict[str, float] | None = None
) -> WriteResult:
    """Write every file of ``scene`` and its manifest to ``out_root/<preset name>/``."""
    import time

    timings = dict(timings or {})
    target = check_output_root(out_root) / scene.name
    made: dict = {}

    def finish(records: dict[str, tuple[int, str]]) -> dict[str, bytes]:
        # Rendering and writing overlap: "write" is the time until the last file is on disk.
        timings["write"] = time.perf_counter() - t0
        made["manifest"] = manifest(scene, records, timings)
        return {MANIFEST: json.dumps(made["manifest"], indent=2).encode() + b"\n"}

    t0 = time.perf_counter()
    records = commit_folder(render_stream(scene, preset), target, finish)
    names = sorted(n for n in records if n != MANIFEST)
    return WriteResult(target, (*names, MANIFEST), made["manifest"])
