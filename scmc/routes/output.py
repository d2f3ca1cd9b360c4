"""Writing a solution: the scmc-mesh file and its PNG preview, staged together."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from ..checks import check_mesh
from ..codec import mesh_json_text
from ..errors import SCMCError
from ..progress import Progress
from ..scmc_mesh import SCMCMesh
from ..staging import output_path, staged_outputs

WRITING_STAGES = 2          # the invariants verified, the file written (and the preview)


def checked_output(output: str | os.PathLike) -> Path:
    """Validate the mesh output path before any work (the preview goes to NAME.png)."""
    out = Path(output)
    if out.is_dir():
        raise SCMCError(f"output {out} is a folder; give a file name such as mesh.json")
    if out.suffix.lower() == ".png":
        raise SCMCError(f"output {out} ends in .png, which is the preview's name; use .json")
    output_path(out)
    output_path(out.with_suffix(".png"))
    return out


def write_mesh_outputs(mesh: SCMCMesh, out: Path, progress: Progress,
                       preview: Callable[[Path], None] | None) -> None:
    """The scmc-mesh file and (if ``preview`` is a writer) the PNG next to it, staged
    together: either both appear or neither. A mesh that fails its own invariants (a
    degenerate net: t at 1 for M−, a nearly cylindrical patch) is refused, not written."""
    with progress.stage("verify every scmc-mesh invariant"):
        report = check_mesh(mesh)
    if not report.ok:
        raise SCMCError(f"the solved mesh fails its invariants, not written: {report.summary()}")
    targets = [out] + ([out.with_suffix(".png")] if preview is not None else [])
    with staged_outputs(*targets) as temps:
        with progress.stage(f"write {out}"):
            temps[0].write_text(mesh_json_text(mesh), encoding="utf-8")
        if preview is not None:
            with progress.stage(f"preview {targets[1]}"):
                preview(temps[1])
