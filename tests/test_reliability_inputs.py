"""Hostile input files and numbers: one line on stderr, the right exit code, nothing written."""

from __future__ import annotations

import os

import pytest

from reliability_support import (assert_contract, assert_one_line_error, dump_json, hidden_entries,
                                 run_cli, small_mesh_dict, snapshot, write_small_mesh)

HUGE = 10 ** 5000 - 1  # 5,000 digits


def mutant(tmp_path, name="bad.json", **fields):
    data = small_mesh_dict()
    for key, value in fields.items():
        data[key] = value(data[key]) if callable(value) else value
    return dump_json(data, tmp_path / name)


def commands(path, tmp_path):
    """The three readers of a mesh file, each with its output in ``tmp_path/out``."""
    out = str(tmp_path / "out")
    return [("check", str(path)),
            ("export", str(path), "--out", out, "-q", "--no-preview", "--no-glb"),
            ("nest", str(path), "--out", out, "-q", "--no-preview", "--method", "shelf")]


@pytest.mark.parametrize("field", ["t", "scale", "vertices", "faces", "sphere_radius"])
def test_integers_of_5000_digits(tmp_path, field):
    if field in ("t", "scale"):
        path = mutant(tmp_path, **{field: HUGE})
    else:
        path = mutant(tmp_path, **{field: lambda rows: [[HUGE] * len(rows[0]) if isinstance(rows[0], list)
                                                        else HUGE] + rows[1:]})
    for args in commands(path, tmp_path)[:1 if field != "t" else 3]:
        assert_one_line_error(run_cli(*args), 2, "integer of 5000 digits")
    assert hidden_entries(tmp_path) == [] and not (tmp_path / "out").exists()


@pytest.mark.parametrize("scale", [1e160, 1e200, 1e308])
def test_absurd_scale(tmp_path, scale):
    path = mutant(tmp_path, scale=scale)
    for args in commands(path, tmp_path)[:2]:
        run = run_cli(*args)
        assert_contract(run, 1, 2)
    assert not (tmp_path / "out").exists()


def test_index_of_two_to_the_63_no_warning(tmp_path):
    path = mutant(tmp_path, faces=lambda rows: [[2 ** 63] + rows[0][1:]] + rows[1:])
    assert_one_line_error(run_cli("check", str(path)), 2, "faces")


def test_all_zero_vertices_forced(tmp_path):
    path = mutant(tmp_path, vertices=lambda rows: [[0, 0, 0]] * len(rows))
    run = run_cli(*commands(path, tmp_path)[1], "--force")
    assert_contract(run, 1, 2)
    assert run.returncode != 0 and not (tmp_path / "out").exists()


@pytest.mark.parametrize("change", ["radii doubled", "scale doubled", "radius 1e-320"])
def test_export_refuses_what_check_refuses(tmp_path, change):
    edit = {"radii doubled": {"sphere_radius": lambda r: [2 * x for x in r]},
            "scale doubled": {"scale": lambda s: 2 * s},
            "radius 1e-320": {"sphere_radius": lambda r: [1e-320] + r[1:]}}[change]
    path = mutant(tmp_path, **edit)
    check, export = commands(path, tmp_path)[:2]
    refused = run_cli(*check)
    assert refused.returncode in (1, 2)      # a failed invariant (1) or a refused number (2)
    run = run_cli(*export)
    assert_contract(run, refused.returncode)
    assert "check failed" in run.stderr or refused.returncode == 2
    assert not (tmp_path / "out").exists() and hidden_entries(tmp_path) == []


@pytest.mark.parametrize("suffix", [".json", ".csv"])
def test_fifo_refused_without_blocking(tmp_path, suffix):
    fifo = tmp_path / f"pipe{suffix}"
    os.mkfifo(fifo)
    for args in commands(fifo, tmp_path)[:1 if suffix == ".csv" else 3]:
        if suffix == ".csv":
            args = ("nest", str(fifo), "--out", str(tmp_path / "out"), "-q", "--no-preview")
        run = run_cli(*args, timeout=15)
        assert_one_line_error(run, 2, "pipe", "regular file")


def test_character_device_refused(tmp_path):
    assert_one_line_error(run_cli("check", "/dev/zero", timeout=30), 2, "/dev/zero", "regular file")


def test_trailing_slash_refused(tmp_path):
    path = write_small_mesh(tmp_path / "m.json")
    assert_one_line_error(run_cli("check", f"{path}/"), 2, "m.json")


def test_folder_as_mesh_refused(tmp_path):
    assert_one_line_error(run_cli("check", str(tmp_path)), 2)


@pytest.mark.parametrize("args", [
    ("generate", "unduloid", "--neck", "0.3", "--cells", "4", "4", "--step", "0.1", "--t", "1e308"),
    ("generate", "trinoid", "--end-angle", "1e-9"),
    ("generate", "unduloid", "--neck", "1e-320", "--cells", "4", "4", "--step", "0.1"),
], ids=["t-1e308", "end-angle-1e-9", "neck-1e-320"])
def test_generate_absurd_numbers_are_input_errors(tmp_path, args):
    out = tmp_path / "g.json"
    run = run_cli(*args, "-o", str(out), "--no-preview", "-q")
    assert_one_line_error(run, 2)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("option", ["--beam-height", "--joint", "--glass-thickness"])
def test_export_absurd_sizes_are_input_errors(tmp_path, option):
    path = write_small_mesh(tmp_path / "m.json")
    run = run_cli("export", str(path), "--out", str(tmp_path / "out"), "-q", option, "1e308")
    assert_one_line_error(run, 2, option)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]


def test_check_absurd_beam_height(tmp_path):
    path = write_small_mesh(tmp_path / "m.json")
    run = run_cli("check", str(path), "--beam-height", "1e308")
    assert_contract(run, 1, 2)


def test_ezdxf_silent_without_a_writable_home(tmp_path):
    path = write_small_mesh(tmp_path / "m.json")
    env_home = {"HOME": "/proc", "XDG_CACHE_HOME": "/proc/cache"}
    from reliability_support import cli_env

    run = run_cli("nest", str(path), "--out", str(tmp_path / "n"), "-q", "--no-preview",
                  "--method", "shelf", env=cli_env(**env_home))
    assert_contract(run, 0)
    assert run.stderr == ""


def test_existing_output_untouched_when_the_input_is_bad(tmp_path):
    out = tmp_path / "out"
    good = write_small_mesh(tmp_path / "m.json")
    assert_contract(run_cli("export", str(good), "--out", str(out), "-q", "--no-preview",
                            "--no-glb"), 0)
    before = snapshot(out)
    bad = mutant(tmp_path, t=0.5)
    assert_one_line_error(run_cli("export", str(bad), "--out", str(out), "-q"), 2, "'t'")
    assert snapshot(out) == before and hidden_entries(tmp_path) == []
