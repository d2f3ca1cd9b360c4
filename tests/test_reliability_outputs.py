"""Output folders: replace only what this tool wrote, never the input, never through a link."""

from __future__ import annotations

import os
import shutil

import pytest

from reliability_support import (assert_contract, assert_one_line_error, hidden_entries,
                                 run_cli, snapshot, write_small_mesh)

FAST = ("-q", "--no-preview", "--no-glb")


@pytest.fixture()
def mesh_file(tmp_path):
    return write_small_mesh(tmp_path / "mesh.json")


def export(mesh, out, *extra):
    return run_cli("export", str(mesh), "--out", str(out), *FAST, *extra)


def earlier_export(small_export, out):
    """An earlier ``export`` of the small mesh with ``FAST`` (the session's run) at ``out``."""
    shutil.copytree(small_export / "fab", out, symlinks=True)
    return out


def test_unrelated_folder_is_refused_and_kept(mesh_file, tmp_path):
    out = tmp_path / "photos"
    out.mkdir()
    (out / "holiday.jpg").write_bytes(b"not mine")
    before = snapshot(out)
    assert_one_line_error(export(mesh_file, out), 2, "photos", "--force")
    assert snapshot(out) == before
    assert hidden_entries(tmp_path) == []


def test_force_replaces_an_unrelated_folder(mesh_file, tmp_path):
    out = tmp_path / "old"
    out.mkdir()
    (out / "stale.txt").write_text("x")
    assert_contract(export(mesh_file, out, "--force"), 0)
    assert not (out / "stale.txt").exists() and (out / "gridshell.step").is_file()
    assert hidden_entries(tmp_path) == []


def test_own_output_is_replaced(mesh_file, tmp_path, small_export):
    out = earlier_export(small_export, tmp_path / "fab")
    first = snapshot(out)
    assert_contract(export(mesh_file, out), 0)
    assert snapshot(out) == first   # deterministic to the byte (the 3dm too), replaced without --force
    assert hidden_entries(tmp_path) == []


@pytest.mark.parametrize("force", [(), ("--force",)])
def test_folder_holding_the_input_is_never_replaced(mesh_file, tmp_path, force):
    before = snapshot(tmp_path)
    assert_one_line_error(export(mesh_file, tmp_path, *force), 2, "mesh.json")
    assert snapshot(tmp_path) == before


def test_own_output_holding_the_input_is_never_replaced(tmp_path, small_export):
    out = earlier_export(small_export, tmp_path / "fab")
    inside = write_small_mesh(out / "copy.json")
    before = snapshot(out)
    assert_one_line_error(export(inside, out, "--force"), 2, "copy.json")
    assert snapshot(out) == before


def test_symlinked_out_keeps_the_link(mesh_file, tmp_path, small_export):
    real = earlier_export(small_export, tmp_path / "real")
    link = tmp_path / "link"
    link.symlink_to(real)
    (real / "gridshell.step").write_text("older export")
    assert_contract(export(mesh_file, link), 0)
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert (real / "gridshell.step").read_text().startswith("ISO-10303-21;")
    assert hidden_entries(tmp_path) == []


@pytest.mark.parametrize("out", [".", "", "./", "mesh.json/.."])
def test_dot_and_empty_out_refused_before_the_work(mesh_file, tmp_path, out):
    before = snapshot(tmp_path)
    run = run_cli("export", "mesh.json", "--out", out, cwd=tmp_path)   # no -q: no stage may start
    assert_one_line_error(run, 2, "--out")
    assert not [line for line in run.stderr.splitlines() if line.startswith("[")]
    assert snapshot(tmp_path) == before


def test_out_that_is_a_file_refused(mesh_file, tmp_path):
    target = tmp_path / "notes.txt"
    target.write_text("keep")
    assert_one_line_error(export(mesh_file, target), 2, "notes.txt")
    assert target.read_text() == "keep"


def test_nest_follows_the_same_rule(mesh_file, tmp_path):
    out = tmp_path / "photos"
    out.mkdir()
    (out / "holiday.jpg").write_bytes(b"not mine")
    before = snapshot(out)
    run = run_cli("nest", str(mesh_file), "--out", str(out), "--method", "shelf", "-q", "--no-preview")
    assert_one_line_error(run, 2, "photos")
    assert snapshot(out) == before
    run = run_cli("nest", str(mesh_file), "--out", str(tmp_path), "--method", "shelf", "-q",
                  "--no-preview", "--force")
    assert_one_line_error(run, 2, "mesh.json")
    assert (tmp_path / "mesh.json").is_file()
