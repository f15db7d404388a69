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
from concurrent.futures import ThreadPoolExecutor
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


def render_files(scene: Scene, preset: Preset) -> dict[str, bytes]:
    """Every output file of ``scene`` as bytes, by relative path, sorted.

    The main ``planet`` file holds the whole scene (glTF: LODs through MSFT_lod;
    USD: a 'lod' variant set). With ``output.lod_files`` the glTF formats also
    write each LOD as its own ``planet_LOD<i>`` file, for engines without MSFT_lod.
    """
    files: dict[str, bytes] = {}
    planet = scene.node("planet")
    main = scene.subset(scene.nodes, scene.name, scene.instancers)  # not the standalone assets
    for fmt in preset.output.formats:
        files.update(write(fmt, main, "planet"))
        if preset.output.lod_files and fmt in PER_LOD_FORMATS:
            for i in range(len(planet.chain)):
                files.update(write(fmt, scene.lod_scene("planet", i), f"planet_LOD{i}"))
        for node in scene.standalone:
            files.update(write(fmt, scene.subset((node,), node.name), node.name))
        if fmt in PER_LOD_FORMATS:
            # Each prototype on its own, LODs through MSFT_lod, for engines that
            # scatter themselves (USD already has a layer per asset in assets/).
            for proto in scene.prototypes():
                files.update(write(fmt, scene.subset((proto,), proto.name), f"assets/{proto.name}"))
    return dict(sorted(files.items()))


def manifest(scene: Scene, files: dict[str, bytes], timings: dict[str, float]) -> dict:
    """The manifest: files with sha256 and size, counts per LOD, seed, stage timings."""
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
            {"path": name, "bytes": len(data), "sha256": digest}
            for (name, data), digest in zip(files.items(), _sha256_all(files), strict=True)
        ],
        "lods": lods,
        "meshes": meshes,
        "timings": {k: round(v, 4) for k, v in timings.items()},
    }


def _workers(files: dict[str, bytes]) -> int:
    """Threads for hashing and writing ``files``: hashlib and file writes release
    the GIL, so large files go about twice as fast on two cores."""
    return max(1, min(len(files), os.cpu_count() or 1, 4))


def _sha256_all(files: dict[str, bytes]) -> list[str]:
    """sha256 hex digests of the values of ``files``, in order (on threads)."""
    with ThreadPoolExecutor(_workers(files)) as pool:
        return list(pool.map(lambda data: hashlib.sha256(data).hexdigest(), files.values()))


def _write_synced(path: Path, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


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


def commit_folder(files: dict[str, bytes], target: Path) -> None:
    """Write ``files`` into ``target`` atomically (temporary folder, then renames)."""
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
    try:
        for folder in sorted({(tmp / name).parent for name in files}):
            folder.mkdir(parents=True, exist_ok=True)
        # Written and synced on threads; the first failure (or interrupt) is
        # raised here once every started write has ended.
        with ThreadPoolExecutor(_workers(files)) as pool:
            try:
                for _ in pool.map(lambda it: _write_synced(tmp / it[0], it[1]), files.items()):
                    pass
            except BaseException:
                pool.shutdown(cancel_futures=True)  # the files not started stay unwritten
                raise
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


def write_outputs(
    scene: Scene, preset: Preset, out_root: str | Path, timings: dict[str, float] | None = None
) -> WriteResult:
    """Write every file of ``scene`` and its manifest to ``out_root/<preset name>/``."""
    import time

    t0 = time.perf_counter()
    files = render_files(scene, preset)
    timings = dict(timings or {})
    timings["write"] = time.perf_counter() - t0
    man = manifest(scene, files, timings)
    files[MANIFEST] = json.dumps(man, indent=2).encode() + b"\n"
    target = check_output_root(out_root) / scene.name
    commit_folder(files, target)
    return WriteResult(target, tuple(files), man)
