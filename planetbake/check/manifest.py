"""The manifest: every listed file present, with the size and sha256 listed; its
per-LOD counts equal to what the main glTF file holds."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path, PurePosixPath

from ..readers.gltf import GltfFile, draws, lod_count
from .runner import Emit

MANIFEST = "manifest.json"


def load_manifest(folder: Path, emit: Emit) -> dict | None:
    """The parsed manifest, or None after emitting why it cannot be had."""
    path = folder / MANIFEST
    if not path.is_file():
        emit("", "missing; expected the manifest.json every bake writes")
        return None
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        emit("", f"does not parse as JSON: {exc}")
        return None
    if not isinstance(manifest, dict) or not isinstance(manifest.get("files"), list):
        emit("/files", "missing or not a list; expected one entry per file written")
        return None
    return manifest


def listed_files(manifest: dict | None) -> list[str]:
    if manifest is None:
        return []
    return [str(f.get("path")) for f in manifest["files"] if isinstance(f, dict) and "path" in f]


def check_files(folder: Path, manifest: dict | None, emit_file) -> None:
    """Each entry of ``files``: a safe relative path, present, its size and sha256.

    emit_file(file, element, message) names the listed file in each finding.
    """
    if manifest is None:
        return
    for i, entry in enumerate(manifest["files"]):
        element = f"{MANIFEST}#/files/{i}"
        if not isinstance(entry, dict) or not {"path", "bytes", "sha256"} <= set(entry):
            emit_file(MANIFEST, f"/files/{i}", "expected an object with path, bytes and sha256")
            continue
        rel = str(entry["path"])
        parts = PurePosixPath(rel).parts
        if rel.startswith("/") or ".." in parts or not parts:
            emit_file(MANIFEST, f"/files/{i}/path", f"{rel!r} is not a path inside the folder")
            continue
        path = folder / rel
        if not path.is_file():
            emit_file(rel, element, "listed in the manifest but missing from the folder")
            continue
        data = path.read_bytes()
        if len(data) != entry["bytes"]:
            emit_file(rel, element, f"is {len(data)} bytes, expected {entry['bytes']} "
                      "(the manifest's)")  # fmt: skip
        digest = hashlib.sha256(data).hexdigest()
        if digest != entry["sha256"]:
            emit_file(rel, element, f"sha256 is {digest[:16]}..., expected "
                      f"{str(entry['sha256'])[:16]}... (the manifest's): the file changed "
                      "after the bake")  # fmt: skip


def check_lods(manifest: dict | None, main: GltfFile | None, emit: Emit) -> None:
    """``lods[i].vertices`` and ``faces`` equal the planet's LOD i in the main file."""
    if manifest is None or main is None or not isinstance(manifest.get("lods"), list):
        return
    n = lod_count(main.doc)
    if len(manifest["lods"]) != n:
        emit("/lods", f"lists {len(manifest['lods'])} LODs, {main.name} has {n}")
        return
    for i, entry in enumerate(manifest["lods"]):
        planet = [d for d in draws(main, i) if d.name.startswith("planet")]
        if not planet or not isinstance(entry, dict):
            continue
        vertices, faces = int(planet[0].positions.shape[0]), planet[0].face_count
        for key, actual in (("vertices", vertices), ("faces", faces)):
            if entry.get(key) != actual:
                emit(f"/lods/{i}/{key}", f"is {entry.get(key)}, {main.name} LOD{i} has {actual}")
