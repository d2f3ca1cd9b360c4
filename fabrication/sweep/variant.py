"""One variant of a sweep: its content address, and its stages run through the library.

A variant's folder ``variants/<key>`` is named by a SHA-256 of everything that decides its
files — the tool's version, the stages, every option, the content (not the name) of every
input file and the stages whose files are kept — so the same variant always lands in the same
folder and a finished one is recognised by its ``result.json``. The folder is written in a
staging folder beside it and renamed into place (:func:`scmc.staging.staged_folder`): a
variant is either wholly there or absent, whatever happens to the process writing it.

A film (``inflate``) depends on the inflate options alone, so the variants that share them
share one film task (:func:`run_film`); the rest of the chain runs in :func:`run_variant`.
"""

from __future__ import annotations

import hashlib
import json
import os
import resource
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scmc import __version__
from scmc.errors import SCMCError
from scmc.staging import staged_folder

from . import metrics as m
from .spec import SweepSpec

RESULT = "result.json"
VARIANTS = "variants"


def digest(data: bytes) -> str:
    return "sha256:" + hashlib.sha256(data).hexdigest()


def _canonical(options: dict[str, dict[str, Any]], inputs: dict[str, str]) -> dict[str, Any]:
    """Options with each input file replaced by the digest of its content."""
    return {stage: {k: inputs[f"{stage}.{k}"] if isinstance(v, Path) else v for k, v in opts.items()}
            for stage, opts in options.items()}


def content_key(payload: dict[str, Any]) -> str:
    """First 20 hex digits of the SHA-256 of ``payload`` as canonical JSON."""
    text = json.dumps({"tool": f"scmc-fab {__version__}", **payload}, sort_keys=True,
                      separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@dataclass(frozen=True)
class VariantTask:
    """Everything a worker needs to run one variant (small and picklable; the input files'
    bytes travel separately, scattered once)."""

    key: str
    params: dict[str, Any]
    stages: tuple[str, ...]
    options: dict[str, dict[str, Any]]       # input paths replaced by their digests
    keep: tuple[str, ...]
    film_key: str | None


def plan(spec: SweepSpec, inputs: dict[str, str]) -> list[VariantTask]:
    """The tasks of every variant, in SPEC order; ``inputs``: "stage.option" -> digest."""
    tasks = []
    for params in spec.variants():
        options = _canonical(spec.options(params), inputs)
        film = content_key({"inflate": options["inflate"]}) if "inflate" in spec.stages else None
        key = content_key({"stages": spec.stages, "options": options, "keep": sorted(spec.keep)})
        tasks.append(VariantTask(key, params, spec.stages, options, spec.keep, film))
    return tasks


class WorkerUnfit(SCMCError):
    """The worker cannot run this stage at all (not the variant's fault): nothing is written,
    the variant is 'lost' and ``--resume`` runs it again on fitter workers."""


def one_line(exc: BaseException) -> str:
    """An error as one line: the library's own message, or the exception's type and text."""
    text = str(exc) if isinstance(exc, SCMCError) else f"{type(exc).__name__}: {exc}"
    return " ".join(text.split()) or type(exc).__name__


def run_film(options: dict[str, Any], files: dict[str, tuple[str, bytes]]) -> dict[str, Any]:
    """Inflate the film of ``options`` (``boundary`` is a digest into ``files``) in a
    temporary folder; its files come back as bytes, or the error as one line (naming the
    boundary file as the SPEC did, not the temporary copy)."""
    from scmc.film import inflate_file

    clock = time.perf_counter()
    opts = dict(options)
    name, boundary = files[opts.pop("boundary")]
    with tempfile.TemporaryDirectory(prefix="scmc-film-") as tmp:
        (Path(tmp) / name).write_bytes(boundary)
        try:
            inflate_file(Path(tmp) / name, Path(tmp) / "film.ply", preview=False, **opts)
        except Exception as exc:   # recorded as the variant's error, the sweep goes on
            error = one_line(exc).replace(f"{tmp}/", "")
            return {"error": error, "time": time.perf_counter() - clock}
        out = {name: (Path(tmp) / name).read_bytes() for name in ("film.ply", "film.json")}
    return {"files": out, "time": time.perf_counter() - clock}


def run_variant(task: VariantTask, film: dict[str, Any] | None, files: dict[str, tuple[str, bytes]],
                root: str) -> dict[str, Any]:
    """Run the variant's stages in a staging folder renamed to ``root/variants/<key>``;
    returns its row (also written there as ``result.json``). A stage that fails ends the
    chain with its one-line error; the row keeps the metrics of the stages before it."""
    clock = time.perf_counter()
    folder = Path(root) / VARIANTS / task.key
    row: dict[str, Any] = {"variant": task.key, "params": task.params, "status": "ok", "stage": None,
                           "error": None, "metrics": {}, "times": {}}
    with staged_folder(folder, "sweep-variant", force=True) as tmp:
        stage = "inflate"
        try:
            if film is not None:
                row["times"]["inflate"] = film["time"]
                if "error" in film:
                    raise SCMCError(film["error"])
                for name, data in film["files"].items():
                    (tmp / name).write_bytes(data)
                row["metrics"].update(m.film_metrics(tmp / "film.json"))
            for stage in task.stages:
                if stage != "inflate":
                    start = time.perf_counter()
                    row["metrics"].update(STAGE_RUNNERS[stage](tmp, task.options, files))
                    row["times"][stage] = time.perf_counter() - start
        except WorkerUnfit:
            raise
        except Exception as exc:   # recorded as the variant's error, the sweep goes on
            # files named by where they are kept, not by the staging folder's passing name
            row.update(status="failed", stage=stage, error=one_line(exc).replace(str(tmp), str(folder)))
        _drop_unkept(tmp, task.keep)
        row["times"]["total"] = time.perf_counter() - clock
        row["worker"] = f"{os.uname().nodename}:{os.getpid()}"
        row["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        (tmp / RESULT).write_text(json.dumps(row, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return row


# the files each stage writes into the variant folder
STAGE_FILES = {"inflate": ("film.ply", "film.json"), "generate": ("mesh.json",),
               "export": ("export",), "nest": ("nesting",)}


def _drop_unkept(tmp: Path, keep: tuple[str, ...]) -> None:
    for stage, names in STAGE_FILES.items():
        if stage in keep:
            continue
        for name in names:
            path = tmp / name
            if path.is_dir():
                shutil.rmtree(path)
            elif path.exists():
                path.unlink()


def _spec_and_options(kind: type, opts: dict[str, Any]):
    """The route's spec and the shared options from one flat dict of the sweep's options."""
    from dataclasses import fields

    from scmc.routes import Options

    own = {f.name for f in fields(kind)}   # the route's own (the mesh's units are its input's)
    spec = kind(**{k: v for k, v in opts.items() if k in own})
    return spec, Options(**{k: v for k, v in opts.items() if k not in own})


def _generate(tmp: Path, options: dict[str, dict[str, Any]], files: dict[str, tuple[str, bytes]]) -> dict[str, Any]:
    """The S-CMC mesh of the surface, written as ``mesh.json``."""
    opts = dict(options["generate"])
    surface = opts.pop("surface")
    out = tmp / "mesh.json"
    from scmc.routes import MeshSpec, NoidSpec, UnduloidSpec, generate_file

    source = None
    if surface == "unduloid":
        centre = opts.pop("centre", "bulge")
        opts["centre"] = centre if centre in ("bulge", "neck") else float(centre)
        kind = UnduloidSpec
    elif surface in ("trinoid", "noid"):
        opts.setdefault("ends", 3 if surface == "trinoid" else 4)
        kind = NoidSpec
    else:
        if "synclastic_core" in opts:
            opts["core_only"] = opts.pop("synclastic_core")
        source = tmp / "film.ply"
        if "file" in opts:
            name, data = files[opts.pop("file")]
            source = tmp / "input" / name   # the file's own name (and suffix: its format)
            source.parent.mkdir()
            source.write_bytes(data)
        opts["surface"] = source
        kind = MeshSpec
    spec, options = _spec_and_options(kind, opts)
    generate_file(spec, out, options, preview=False)
    if source is not None and source.parent.name == "input":
        shutil.rmtree(source.parent)
    return m.mesh_metrics(out)


def _check(tmp: Path, options: dict[str, dict[str, Any]], files: dict[str, tuple[str, bytes]]) -> dict[str, Any]:
    """``scmc-fab check`` on the mesh: every invariant (and the offsets for a beam height)."""
    from scmc.checks import check_mesh
    from scmc.codec import read_scmc_mesh
    from scmc.errors import CheckFailed

    opts = options.get("check", {})
    mesh = read_scmc_mesh(tmp / "mesh.json")
    report = check_mesh(mesh, tol=opts.get("tol", 1e-9))
    found = m.check_metrics_of(report)
    if "beam_height" in opts:
        from fabrication.offsets import check_offsets

        offsets = check_offsets(mesh, opts["beam_height"], tol=opts.get("tol", 1e-9))
        if not offsets.ok:
            raise CheckFailed(f"check failed: {offsets.summary()}")
    if not report.ok:
        raise CheckFailed(f"check failed: {report.summary()}")
    return found


def may_fork(stage: str) -> None:
    """The export forks its writers and the nesting its solvers: a daemonic process (a Dask
    worker under a nanny, by default) may not, so say how to start the workers."""
    import multiprocessing

    if multiprocessing.current_process().daemon:
        raise WorkerUnfit(f"{stage} forks processes, which a daemonic Dask worker may not: start the "
                        "workers with --no-nanny or DASK_DISTRIBUTED__WORKER__DAEMON=False")


def _export(tmp: Path, options: dict[str, dict[str, Any]], files: dict[str, tuple[str, bytes]]) -> dict[str, Any]:
    """:func:`fabrication.export.export_gridshell` into ``export/``."""
    from scmc.codec import read_scmc_mesh

    may_fork("export")
    from fabrication.export import ExportOptions, export_gridshell

    opts = dict(options.get("export", {}))
    opts.setdefault("preview", False)
    opts.setdefault("glb", False)
    if "type_tol" in opts:
        opts["type_tol_mm"] = opts.pop("type_tol")
    export_gridshell(read_scmc_mesh(tmp / "mesh.json"), tmp / "export", ExportOptions(**opts))
    return m.export_metrics(tmp / "export")


def _nest(tmp: Path, options: dict[str, dict[str, Any]], files: dict[str, tuple[str, bytes]]) -> dict[str, Any]:
    """The panels of the export (or of the mesh) nested on stock sheets, into ``nesting/``."""
    from scmc.errors import CheckFailed

    from fabrication.nesting import (NestingOptions, Sheet, layout_problems, nest_panels, read_parts,
                                     shelf_nest, write_nesting)
    from fabrication.nesting.limits import DEFAULT_TIME_LIMIT

    may_fork("nest")
    opts = dict(options.get("nest", {}))
    length, height = opts.pop("sheet", (6000.0, 3210.0))
    sheet = Sheet(length, height, opts.pop("trim", 20.0))
    method = opts.pop("method", "sparrow")
    options_n = NestingOptions(spacing=opts.get("spacing", 10.0), rotations=opts.get("rotations", "free"),
                               allow_mirror=opts.get("allow_mirror", False),
                               time_limit=opts.get("time_limit", DEFAULT_TIME_LIMIT),
                               seed=opts.get("seed", 0), evaluations=opts.get("evaluations"))
    sheet.check()
    options_n.check(sheet)
    source = tmp / "export" if (tmp / "export").is_dir() else tmp / "mesh.json"
    result = (nest_panels if method == "sparrow" else shelf_nest)(read_parts(source), sheet, options_n)
    problems = layout_problems(result)
    if problems:
        raise CheckFailed(f"layout check failed: {problems[0]} ({len(problems)} problem(s))")
    write_nesting(result, tmp / "nesting", preview=False)
    return m.nest_metrics(tmp / "nesting", sheet.usable_area)


STAGE_RUNNERS = {"generate": _generate, "check": _check, "export": _export, "nest": _nest}
