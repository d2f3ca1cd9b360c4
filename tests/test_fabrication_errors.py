"""``scmc-fab export`` on bad input: one-line error, non-zero exit, nothing left behind."""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from fabrication.export import ExportOptions, export_gridshell
from scmc.routes import Options, UnduloidSpec, generate
from scmc.errors import CheckFailed, SCMCError
from scmc.codec import write_scmc_mesh
from scmc.scmc_mesh import SCMCMesh

from conftest import run_cli


@pytest.fixture(scope="module")
def mesh():

    return generate(UnduloidSpec(0.3, (6, 6), 0.1), Options(scale=10)).mesh


@pytest.fixture()
def mesh_file(mesh, tmp_path):
    path = tmp_path / "mesh.json"
    write_scmc_mesh(mesh, path)
    return path


def grid_quad_mesh(n: int = 4) -> SCMCMesh:
    """A curved quad grid with its unit normals as 'Gauss map': valid format, not S-CMC."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    x, y = i.ravel() * 1.0, j.ravel() * 1.0
    z = 0.05 * (x ** 2 + 0.5 * y ** 2)
    V = np.column_stack([x, y, z])
    N = np.column_stack([-0.1 * x, -0.05 * y, np.ones_like(x)])
    N /= np.linalg.norm(N, axis=1)[:, None]
    idx = lambda a, b: a * (n + 1) + b  # noqa: E731
    faces = [[idx(a, b), idx(a + 1, b), idx(a + 1, b + 1), idx(a, b + 1)] for a in range(n) for b in range(n)]
    edges = [[idx(a, b), idx(a + 1, b), 1] for a in range(n) for b in range(n + 1)]
    edges += [[idx(a, b), idx(a, b + 1), 2] for a in range(n + 1) for b in range(n)]
    E = np.array(edges)
    return SCMCMesh(vertices=V, faces=np.array(faces), edges=E[:, :2], family=E[:, 2], gauss=N,
                    sphere_radius=np.full(len(V), 0.5), curvature_sign=np.ones(len(V), int), t=1.0)


def leftovers(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name not in ("mesh.json",))


def assert_one_line_error(proc: subprocess.CompletedProcess, code: int, *words: str) -> None:
    assert proc.returncode == code, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if not line.startswith("[")]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("scmc-fab: error: ")
    for w in words:
        assert w in lines[0], lines[0]


def test_non_scmc_quad_mesh_refused(tmp_path):
    path = tmp_path / "mesh.json"
    write_scmc_mesh(grid_quad_mesh(), path)
    proc = run_cli("export", str(path), "--out", str(tmp_path / "fab"))
    assert_one_line_error(proc, 1, "check failed", "incircle", "--force")   # what check refuses
    assert leftovers(tmp_path) == []


def test_constant_normals_refused_and_forced_without_traceback(tmp_path):
    """A flat grid whose Gauss map is one point: every G edge has zero length."""
    flat = grid_quad_mesh()
    flat = dataclasses.replace(flat, vertices=flat.vertices * [1, 1, 0],
                               gauss=np.tile([0.0, 0.0, 1.0], (flat.n_vertices, 1)))
    path = tmp_path / "mesh.json"
    write_scmc_mesh(flat, path)
    proc = run_cli("export", str(path), "--out", str(tmp_path / "fab"))
    assert_one_line_error(proc, 1, "check failed", "G faces planar", "--force")
    # --force exports anyway: the degenerate offsets are recorded as undefined, not a crash
    forced = run_cli("export", str(path), "--out", str(tmp_path / "fab"), "--force", "-q")
    assert forced.returncode == 0 and forced.stderr == "", forced.stderr
    report = json.loads((tmp_path / "fab" / "offset-check.json").read_text())
    assert report["ok"] is False and report["undefined_edges"]
    assert (tmp_path / "fab" / "gridshell.step").is_file()
    assert len(list((tmp_path / "fab" / "panels").glob("P*.dxf"))) == flat.n_faces


def test_perturbed_mesh_refused_then_forced(mesh, tmp_path):
    V = mesh.vertices.copy()
    V[10] += [1e-4, 0, 0]
    bad = dataclasses.replace(mesh, vertices=V)
    with pytest.raises(CheckFailed, match="check failed: M faces planar"):
        export_gridshell(bad, tmp_path / "fab", ExportOptions(preview=False))
    assert list(tmp_path.iterdir()) == []
    res = export_gridshell(bad, tmp_path / "fab", ExportOptions(preview=False, force=True))
    data = json.loads((tmp_path / "fab" / "offset-check.json").read_text())
    assert data["ok"] is False and not res.offsets.ok


@pytest.mark.parametrize("option,value", [("--beam-height", "0"), ("--beam-width", "-0.06"),
                                          ("--joint", "0"), ("--glass-thickness", "nan")])
def test_bad_sizes_cli(mesh_file, tmp_path, option, value):
    proc = run_cli("export", str(mesh_file), "--out", str(tmp_path / "fab"), option, value)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and option in proc.stderr
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("field", ["beam_height", "beam_width", "joint", "glass_thickness"])
def test_bad_sizes_library(mesh, tmp_path, field):
    for value in (0.0, -1.0, float("inf")):
        with pytest.raises(SCMCError, match=field.replace("_", "-")):
            export_gridshell(mesh, tmp_path / "fab", ExportOptions(**{field: value}))
    assert list(tmp_path.iterdir()) == []


def test_unknown_step_writer(mesh, mesh_file, tmp_path):
    proc = run_cli("export", str(mesh_file), "--out", str(tmp_path / "fab"), "--step-writer", "occt")
    assert proc.returncode == 2 and "invalid choice: 'occt'" in proc.stderr
    with pytest.raises(SCMCError, match="'direct' or 'cadquery'"):
        export_gridshell(mesh, tmp_path / "fab", ExportOptions(step_writer="occt"))
    assert leftovers(tmp_path) == []


def test_joint_wider_than_incircle(mesh_file, tmp_path):
    proc = run_cli("export", str(mesh_file), "--out", str(tmp_path / "fab"), "--joint", "2")
    assert_one_line_error(proc, 2, "joint", "incircle", "panel P")
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("option", ["--beam-width", "--beam-height", "--glass-thickness"])
def test_tiny_sizes_named_up_front(mesh_file, tmp_path, option):
    proc = run_cli("export", str(mesh_file), "--out", str(tmp_path / "fab"), option, "1e-9")
    assert_one_line_error(proc, 2, option, "too small")
    assert leftovers(tmp_path) == []


def test_beam_too_wide_for_edges(mesh_file, tmp_path):
    proc = run_cli("export", str(mesh_file), "--out", str(tmp_path / "fab"), "--beam-width", "0.5")
    assert_one_line_error(proc, 2, "edge", "clearance", "--beam-width", "--beam-height")
    assert leftovers(tmp_path) == []


def test_unwritable_output_folder(mesh_file, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    proc = run_cli("export", str(mesh_file), "--out", str(blocker / "fab"))
    assert_one_line_error(proc, 2, "cannot write", "does not exist")
    proc = run_cli("export", str(mesh_file), "--out", str(blocker))
    assert_one_line_error(proc, 2, "cannot write", "not a folder")
    assert blocker.read_text() == "x"
    assert leftovers(tmp_path) == ["a-file"]


def test_missing_mesh_file(tmp_path):
    proc = run_cli("export", str(tmp_path / "nope.json"), "--out", str(tmp_path / "fab"))
    assert_one_line_error(proc, 2, "nope.json")


def test_existing_output_replaced_only_on_success(mesh_file, tmp_path, small_export):
    out = tmp_path / "fab"
    shutil.copytree(small_export / "fab", out, symlinks=True)   # an earlier output of this tool
    (out / "old.txt").write_text("keep until success")
    proc = run_cli("export", str(mesh_file), "--out", str(out), "--joint", "2")
    assert proc.returncode == 2
    assert (out / "old.txt").exists() and leftovers(tmp_path) == ["fab"]
    proc = run_cli("export", str(mesh_file), "--out", str(out), "-q", "--no-preview", "--no-glb")
    assert proc.returncode == 0, proc.stderr
    assert not (out / "old.txt").exists() and (out / "gridshell.step").exists()
    assert not (out / "preview.png").exists() and not (out / "gridshell.glb").exists()
    assert leftovers(tmp_path) == ["fab"]


def test_cli_success_and_progress(mesh_file, tmp_path):
    proc = run_cli("export", str(mesh_file), "--out", str(tmp_path / "fab"))
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("[")]
    stages = [line for line in lines if "done in" in line]
    assert len(stages) == 7
    # a stage long enough to log progress lines under its label ends with its line again, whole
    opened = [line for line in lines if line.endswith(" ...")]
    assert all(any(s.startswith(line + " done in") for s in stages) for line in opened)
    assert "beams" in proc.stdout and "distinct parts" in proc.stdout


def test_help_lists_every_option():
    proc = run_cli("export", "--help")
    assert proc.returncode == 0
    text = " ".join(proc.stdout.split())
    for opt in ("--out", "--beam-height", "--beam-width", "--joint", "--glass-thickness", "--force",
                "--step-writer", "cadquery", "--no-glb", "0.12 m", "0.06 m", "0.02 m", "0.012 m",
                "--formats", "3dm", "ifc", "report", "--type-tol", "--nesting"):
        assert opt in text


def test_top_level_help_is_light():
    code = ("import sys; from scmc.cli import build_parser; build_parser(); "
            "print(any(m.startswith(('OCP', 'matplotlib', 'ezdxf')) for m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.stdout.strip() == "False", proc.stderr


def test_failure_in_side_process_is_one_error_and_cleans_up(mesh, tmp_path, monkeypatch):
    import fabrication.writers.dxf

    def broken(panels, folder, types=None):
        raise OSError(f"no space left writing {panels[0].name}")

    monkeypatch.setattr(fabrication.writers.dxf, "write_panel_dxfs", broken)
    with pytest.raises(SCMCError, match="no space left writing P0"):
        export_gridshell(mesh, tmp_path / "fab", ExportOptions(preview=False))
    assert list(tmp_path.iterdir()) == []
