"""``planetbake check DIR``: verify a bake folder for CI pipelines.

    report = check_folder("out/earthlike")
    report.ok, report.findings, report.to_text(), report.to_json(), report.to_junit()

Checks the manifest (every listed file present, sizes and sha256), every glTF
file (structure, data and geometry: check/gltf.py), every USD layer (usd-core's
validators on every LOD variant, and geometry: check/usd.py), that the per-LOD
files hold the main file's LODs, and the manifest's counts; and that every glTF
file keeps its bake target's promise (check/targets.py: required extensions,
LOD layout, collider names, attribute encodings and quantisation bounds); and the
maps (check/maps.py: the manifest's maps entry, each file's format, size, chunks
and a height map's altitudes); and the tiles (check/tiles.py: the tiling's
adjacency, pentagons, areas and digest, tiles.glb's feature IDs and property
table against tiles.json and the extensions' rules). Raises InputError
only for a folder that does not exist; everything wrong inside it is a finding.
"""

from __future__ import annotations

import functools
import os
import re
import stat
import time
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..formats import FORMATS, suffixes
from ..gltf.document import GltfFile
from ..gltf.walk import draws
from ..guarded import clip, inside
from .gltf import Facts, check_gltf
from .manifest import MANIFEST, check_files, check_lods, listed_files, load_manifest, safe_relative
from .maps import check_maps
from .report import CheckRun, Finding, Report
from .runner import Emit, run_check
from .targets import target_runs
from .tiles import check_tiles
from .usd import check_usd

GLTF_SUFFIXES = suffixes("gltf")
per_part_suffixes = tuple(f.suffix for f in FORMATS.values() if f.lod_files)
USD_SUFFIXES = suffixes("usd")
LOD_FILE = re.compile(
    r"(?P<stem>.+)_LOD(?P<lod>\d+)(?P<ext>" + "|".join(map(re.escape, per_part_suffixes)) + ")"
)


def _files(folder: Path, listed: list[str], suffixes: tuple[str, ...], sub: str = "") -> list[str]:
    base = folder / sub if sub else folder
    found = {str(p.relative_to(folder)) for p in base.glob("*") if p.suffix in suffixes}
    wanted = {
        f
        for f in listed
        if safe_relative(f)
        and Path(f).suffix in suffixes
        and ((folder / f).exists() or (folder / f).is_symlink())
    }
    return sorted(found | wanted)


def _manifest_run(folder: Path) -> tuple[CheckRun, dict | None]:
    findings: list[Finding] = []
    t0 = time.perf_counter()

    def emit(element: str, message: str) -> None:
        findings.append(Finding("manifest.files", MANIFEST, element, message))

    def emit_file(file: str, element: str, message: str) -> None:
        findings.append(Finding("manifest.files", file, element, message))

    manifest = load_manifest(folder, emit)
    check_files(folder, manifest, emit_file)
    return CheckRun("manifest.files", MANIFEST, tuple(findings), time.perf_counter() - t0), manifest


def check_lod_file(rel: str, gf: GltfFile, main: GltfFile, lod: int, emit: Emit) -> None:
    """A per-LOD file holds exactly the main file's LOD ``lod`` of the same node."""
    mine = draws(gf, 0)
    if not mine:
        emit("/nodes", "holds no mesh; expected one LOD of the main file")
        return
    role = mine[0].role  # matched by role, never by name
    theirs = [d for d in draws(main, lod) if d.role == role and d.instances is None]
    if not theirs:
        emit("/nodes/0", f"{main.name} has no {role or 'unlabelled'} node at LOD{lod}")
        return
    a, b = mine[0].positions, theirs[0].positions
    if a.shape != b.shape or not np.array_equal(a, b):
        emit(
            f"{mine[0].pointer}/attributes/POSITION",
            f"{len(a)} vertices differ from "
            f"{main.name}'s LOD{lod} ({len(b)} vertices); expected the same mesh",
        )


def _unsafe(root: Path, rel: str) -> str | None:
    """Why ``root / rel`` must not be handed to a reader outside the guard (usd-core), or None."""
    path = root / rel
    if not inside(path, root):
        return f"resolves outside {str(root)!r}; expected a file of the bake"
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        return f"cannot be read: {exc.strerror}"
    if not stat.S_ISREG(mode):
        return "is not a regular file (a device, FIFO or socket); expected a file of the bake"
    return None


def check_folder(folder: str | Path) -> Report:
    """Every check on the bake in ``folder``; InputError if it is not a folder."""
    root = Path(folder)
    shown = clip(str(folder), 200)
    try:
        exists, is_dir = root.exists(), root.is_dir()
    except (OSError, ValueError) as exc:  # a name over 255 bytes, a NUL character
        raise InputError(f"{shown}: cannot be opened: {exc}") from None
    if not exists:
        raise InputError(f"{shown}: no such folder")
    if not is_dir:
        raise InputError(f"{shown}: not a folder (give the bake's output folder)")
    report = Report(str(folder))
    manifest_run, manifest = _manifest_run(root)
    report.runs.append(manifest_run)
    listed = listed_files(manifest)
    facts = Facts()
    loaded: dict[str, GltfFile] = {}
    for rel in _files(root, listed, GLTF_SUFFIXES):
        runs, gf = check_gltf(root, rel, facts)
        report.runs.extend(runs)
        if gf is not None and not any(r.findings for r in runs if r.check == "geometry.read"):
            loaded[rel] = gf
    for rel, gf in loaded.items():
        m = LOD_FILE.fullmatch(rel)
        main = loaded.get(f"{m['stem']}{m['ext']}") if m else None
        if m and main is not None:
            lod = int(m["lod"])
            report.runs.append(
                run_check(
                    "gltf.lod_files", rel, functools.partial(check_lod_file, rel, gf, main, lod)
                )
            )
    main = next((loaded[f"planet{s}"] for s in GLTF_SUFFIXES if f"planet{s}" in loaded), None)
    lods = manifest.get("lods") if isinstance(manifest, dict) else None
    tiles = set(_tiles_files(manifest))
    for rel, gf in loaded.items():
        if rel in tiles:
            continue  # plain float glTF whatever the target (check/tiles.py holds it)
        levels = len(lods) if gf is main and isinstance(lods, list) else None
        report.runs.extend(target_runs(rel, gf, manifest, levels))
    if manifest is not None and main is not None:
        report.runs.append(
            run_check("manifest.lods", MANIFEST, lambda e: check_lods(manifest, main, e))
        )
    usd = _files(root, listed, USD_SUFFIXES) + _files(root, listed, USD_SUFFIXES, "assets")
    for rel in sorted(set(usd)):
        refused = _unsafe(root, rel)
        if refused is not None:  # usd-core would open a FIFO and wait, or follow a symlink out
            report.runs.append(CheckRun("usd.open", rel, (Finding("usd.open", rel, "", refused),)))
            continue
        # the counts hold for the scene (not for the tiles' layer)
        main_layer = "/" not in rel and manifest is not None and rel not in tiles
        report.runs.extend(check_usd(root, rel, manifest if main_layer else None))
    report.runs.extend(check_maps(root, manifest))
    report.runs.extend(check_tiles(root, manifest))
    return report


def _tiles_files(manifest: dict | None) -> list[str]:
    """The files of the manifest's ``tiles`` entry (none without one)."""
    entry = manifest.get("tiles") if isinstance(manifest, dict) else None
    files = entry.get("files") if isinstance(entry, dict) else None
    return [f for f in files if isinstance(f, str)] if isinstance(files, list) else []


__all__ = ["Finding", "Report", "check_folder"]
