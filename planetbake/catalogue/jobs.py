"""Running one job, and telling whether a job folder already holds its bake.

A job folder ``OUT/<slug>-<key>/`` holds ``job.json`` (the key and what the job
is), ``preset.yaml`` (the job's complete preset, which ``planetbake build``
accepts as is) and the bake itself in ``<preset name>/``, committed atomically
by ``planetbake.write_outputs``. The folder is complete when job.json names the
same key and the bake's manifest verifies (every listed file present with its
size and sha256).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from ..guarded import LIMITS, UnsafeInputError, parse_json, read_bytes
from ..output import MANIFEST, refused, write_atomic
from .expand import Job, code_hash
from .files import GENERATOR, JOB_FILE, PRESET_FILE, job_folder_problem


@dataclass
class JobResult:
    """What became of one job: status 'ok', 'skipped' (a complete bake of the same
    key was there) or 'failed' (with the message); files: (path, bytes) of the bake;
    seconds: wall time of the bake and write; worker: where it ran."""

    job: Job
    status: str
    message: str = ""
    files: list[tuple[str, int]] = field(default_factory=list)
    seconds: float = 0.0
    worker: str = ""
    attempts: int = 1

    def to_json(self) -> dict:
        return {
            **self.job.describe(),
            "status": self.status,
            "message": self.message,
            "files": [{"path": p, "bytes": n} for p, n in self.files],
            "bytes": sum(n for _, n in self.files),
            "seconds": round(self.seconds, 3),
            "worker": self.worker,
            "attempts": self.attempts,
        }


def input_paths(job: Job) -> list[tuple[str, str]]:
    """(path as the preset writes it, guarded-read limit) of every file the job's
    preset reads: each material's texture and each terrain map layer's PNG."""
    out = [
        (decl["texture"], "texture")
        for decl in job.preset.get("materials", {}).values()
        if decl.get("texture")
    ]
    layers = job.preset.get("terrain", {}).get("layers", [])
    return out + [(layer["path"], "map") for layer in layers if layer.get("path")]


def copied(job: Job, rel: str) -> bool:
    """Whether the job folder holds its own copy of input ``rel``: a plain relative
    path below the preset's folder (no ``..``, not absolute) that meets none of the
    job folder's own names (job.json, preset.yaml, the bake's folder). Other inputs
    (outside the folder, with --allow-external-textures) are named absolutely."""
    path = Path(rel)
    if path.is_absolute() or ".." in path.parts or not path.parts:
        return False
    if any(part.startswith(".") for part in path.parts):  # planetbake's temporary names
        return False
    return path.parts[0] not in (JOB_FILE, PRESET_FILE, job.name)


def job_preset_text(job: Job) -> str:
    """The job's complete preset as YAML (JSON is YAML) for ``planetbake build``. Its
    inputs keep the paths the catalogue's preset wrote, relative to the job folder,
    which holds a copy of each (``prepare_folder``): so a farm's bake records what
    the pool's records, and no absolute path. An input that cannot be copied there
    (``copied``) is named by its absolute path instead."""
    data = json.loads(json.dumps(job.preset))
    folder = Path(job.source_dir) if job.source_dir else Path.cwd()
    for decl in data.get("materials", {}).values():
        if decl.get("texture") and not copied(job, decl["texture"]):
            decl["texture"] = str(folder / decl["texture"])
    for layer in data.get("terrain", {}).get("layers", []):
        if layer.get("path") and not copied(job, layer["path"]):
            layer["path"] = str(folder / layer["path"])
    return json.dumps(data, indent=2, sort_keys=True) + "\n"


def has_textures(job: Job) -> bool:
    """Whether the job's build reads an input outside its folder (it needs
    ``--allow-external-textures``)."""
    return any(not copied(job, rel) for rel, _ in input_paths(job))


def prepare_folder(root: Path, job: Job) -> Path:
    """Create ``root/<job folder>`` with job.json, preset.yaml and a copy of each input
    the preset names below its folder (each atomically, so the folder bakes alone),
    after checking again that the folder is this job's (``files.job_folder_problem``:
    ResourceError otherwise). Leftovers of an interrupted bake are the bake's own
    ``output.prepare``'s to remove (by their owner markers)."""
    folder = root / job.folder
    problem = job_folder_problem(folder, job.inputs)
    if problem is not None:
        raise refused(folder, problem)
    folder.mkdir(parents=True, exist_ok=True)
    record = {"generator": GENERATOR, **job.describe(), "code": code_hash()}
    write_atomic(folder / JOB_FILE, json.dumps(record, indent=2).encode() + b"\n")
    source = Path(job.source_dir) if job.source_dir else Path.cwd()
    for rel, limit in input_paths(job):  # after job.json: the folder is ours from here
        if copied(job, rel):
            data = read_bytes(source / rel, limit=LIMITS[limit])
            (folder / rel).parent.mkdir(parents=True, exist_ok=True)
            real = Path(os.path.realpath(folder / rel))
            if not real.is_relative_to(os.path.realpath(folder)):
                raise refused(folder / rel, "leads out of its job folder (a symbolic link)")
            write_atomic(folder / rel, data)
    write_atomic(folder / PRESET_FILE, job_preset_text(job).encode())
    return folder


def verified_files(bake: Path, job: Job) -> list[tuple[str, int]] | None:
    """(path, bytes) of every file of ``job``'s bake in ``bake`` when its manifest is
    planetbake's, for the job's preset and seed, lists the main file of each of the
    job's formats, and every file it lists is there with its size and sha256 (the
    manifest last); else None."""
    try:
        manifest = parse_json(read_bytes(bake / MANIFEST, limit=LIMITS["json"]))
        if not str(manifest["generator"]).startswith("planetbake "):
            return None
        if (manifest["preset"], manifest["seed"]) != (job.name, job.seed):
            return None
        entries = manifest["files"]
        if not {f"planet.{fmt}" for fmt in job.formats} <= {e["path"] for e in entries}:
            return None
        out = []
        for entry in entries:
            rel = str(entry["path"])
            if rel.startswith("/") or ".." in Path(rel).parts:
                return None
            data = read_bytes(bake / rel, limit=LIMITS["gltf"], root=bake)
            if len(data) != entry["bytes"] or hashlib.sha256(data).hexdigest() != entry["sha256"]:
                return None
            out.append((rel, len(data)))
    except (UnsafeInputError, ValueError, KeyError, TypeError):
        return None
    return [*out, (MANIFEST, (bake / MANIFEST).stat().st_size)]


def complete_files(root: Path, job: Job) -> list[tuple[str, int]] | None:
    """The verified files of ``job``'s bake under ``root``, or None if it is not complete."""
    folder = root / job.folder
    try:
        record = parse_json(read_bytes(folder / JOB_FILE, limit=LIMITS["json"]))
    except (UnsafeInputError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("key") != job.key:
        return None
    return verified_files(folder / job.name, job)


def _bake(job: Job, root: Path) -> list[tuple[str, int]]:
    """Bake and write ``job`` into ``root/<preset name>/`` (``root`` is planetbake's
    alone: a damaged bake there is replaced); (path, bytes) of each file."""
    from .. import bake, write_outputs
    from ..bake_folder import bake_inputs
    from ..output import prepare

    preset = job.to_preset()
    with prepare(root, job.name, (*job.inputs, *bake_inputs(preset)), damaged=True) as staging:
        result = write_outputs(bake(preset), preset, staging)
    return [(f["path"], f["bytes"]) for f in result.manifest["files"]] + [
        (MANIFEST, (result.folder / MANIFEST).stat().st_size)
    ]


def _check_code(job_code: str) -> None:
    if code_hash() != job_code:
        raise RuntimeError(
            "this worker runs different planetbake code than the catalogue was keyed "
            "with; install the same version on every worker"
        )


def run_job(job: Job, root: str, code: str) -> JobResult:
    """Bake ``job`` into ``root/<job folder>/`` (in this process); never raises for a
    failing bake: the result says 'failed' with a one-line message."""
    t0 = time.perf_counter()
    try:
        _check_code(code)
        folder = prepare_folder(Path(root), job)
        files = _bake(job, folder)
        return JobResult(
            job, "ok", files=files, seconds=time.perf_counter() - t0, worker=f"pid {os.getpid()}"
        )
    except Exception as exc:
        return JobResult(
            job,
            "failed",
            message=_message(exc),
            seconds=time.perf_counter() - t0,
            worker=f"pid {os.getpid()}",
        )


def bake_to_bytes(job: Job, code: str) -> tuple[JobResult, dict[str, bytes]]:
    """Bake ``job`` in a temporary folder of this machine and return its files as
    bytes (for workers that share no file system with the client)."""
    t0 = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="planetbake-job-"))
    try:
        _check_code(code)
        files = _bake(job, tmp)
        data = {rel: (tmp / job.name / rel).read_bytes() for rel, _ in files}
        worker = _worker_name()
        return JobResult(
            job, "ok", files=files, seconds=time.perf_counter() - t0, worker=worker
        ), data
    except Exception as exc:
        return JobResult(
            job,
            "failed",
            message=_message(exc),
            seconds=time.perf_counter() - t0,
            worker=_worker_name(),
        ), {}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


def _message(exc: BaseException) -> str:
    from ..errors import PlanetbakeError

    if isinstance(exc, PlanetbakeError):
        return str(exc)
    last = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
    where = f" (at {Path(last[0].filename).name}:{last[0].lineno})" if last else ""
    return f"internal error: {type(exc).__name__}: {exc}{where}"
