"""SPEC.toml of ``scmc-fab sweep``: the variants it describes, their content addresses, and
one line with exit code 2 for every bad SPEC (unknown option, empty axis, unreachable
scheduler…)."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from conftest import ROOT, run_cli
from fabrication.sweep import read_spec
from fabrication.sweep.spec import parse_spec
from fabrication.sweep.variant import plan
from scmc.errors import SCMCError

UNDULOID = """
stages = ["generate", "check"]
[generate]
surface = "unduloid"
neck = 0.3
cells = [8, 8]
step = 0.1
[axes]
"generate.neck" = [0.2, 0.3, 0.4]
"generate.step" = { start = 0.08, stop = 0.12, step = 0.02 }
"""


def write(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_product_order_and_ranges(tmp_path):
    spec = read_spec(write(tmp_path, UNDULOID))
    variants = spec.variants()
    # the last axis varies fastest; 0.08 + 2 * 0.02 is written 0.12, not 0.12000000000000001
    assert [tuple(v.values()) for v in variants] == [
        (a, e) for a in (0.2, 0.3, 0.4) for e in (0.08, 0.1, 0.12)]
    assert spec.options(variants[4])["generate"] == {"surface": "unduloid", "neck": 0.3,
                                                      "cells": [8, 8], "step": 0.1}
    assert spec.metrics == ("nodes", "quads", "t", "distance_over_span", "uncovered_fraction",
                            "check_ok", "check_worst")


def test_num_range_includes_both_ends(tmp_path):
    spec = read_spec(write(tmp_path, UNDULOID.replace(
        '{ start = 0.08, stop = 0.12, step = 0.02 }', '{ start = 0.05, stop = 0.15, num = 5 }')))
    assert spec.axes["generate.step"] == [0.05, 0.075, 0.1, 0.125, 0.15]


def test_content_keys(tmp_path):
    """Distinct variants, distinct folders; the same variant, the same key from another
    SPEC file; an input file is addressed by its content, not its name."""
    spec = read_spec(write(tmp_path, UNDULOID))
    keys = [t.key for t in plan(spec, {})]
    assert len(set(keys)) == 9
    other = read_spec(write(tmp_path, UNDULOID.replace('[0.2, 0.3, 0.4]', '[0.3]'), "other.toml"))
    assert [t.key for t in plan(other, {})] == keys[3:6]
    window = (ROOT / "examples" / "boundaries" / "window.json").read_bytes()
    (tmp_path / "a.json").write_bytes(window)
    (tmp_path / "b.json").write_bytes(window)
    film = ('stages = ["inflate"]\n[inflate]\nboundary = "{}"\nvolume = 0.5\n'
            '[axes]\n"inflate.volume" = [0.5, 0.7]\n')
    from fabrication.sweep.driver import read_inputs

    spec_a, spec_b = (read_spec(write(tmp_path, film.format(n), f"{n}.toml")) for n in ("a.json", "b.json"))
    assert [t.key for t in plan(spec_a, read_inputs(spec_a)[1])] == \
           [t.key for t in plan(spec_b, read_inputs(spec_b)[1])]


BAD = [
    ('[generate]\nsurface = "unduloid"\nneck = 0.3\n', "stages: give the stages to run"),
    (UNDULOID.replace("neck = 0.3", "neck = 0.3\nwaist = 2"), "generate.waist: unknown option"),
    (UNDULOID.replace('"generate.neck" = [0.2, 0.3, 0.4]', '"generate.neck" = []'),
     "axes.generate.neck: empty axis"),
    (UNDULOID.replace('stop = 0.12', 'stop = 0.01'), "axes.generate.step: empty axis"),
    (UNDULOID.replace('cells = [8, 8]', 'cells = [8, "x"]'), "generate.cells: expected two whole numbers"),
    (UNDULOID.replace('"generate.neck"', '"export.beam_height"'), "axes.export.beam_height: not an option"),
    (UNDULOID + 'metrics = ["panels"]\n', "metrics"),
    (UNDULOID.replace('stages = ["generate", "check"]',
                      'stages = ["generate", "check"]\nmetrics = ["panels"]'), "'panels' needs the stage 'export'"),
    (UNDULOID.replace('stages = ["generate", "check"]', 'stages = ["generate", "polish"]'),
     "stages: unknown stage 'polish'"),
    ('stages = ["export"]\n', "'export' needs 'generate'"),
    (UNDULOID.replace('[0.2, 0.3, 0.4]', '[0.2, 0.2]'), "axes.generate.neck: a value is repeated"),
    ('stages = ["inflate"]\n[inflate]\nboundary = "nowhere.json"\nvolume = 1\n', "inflate.boundary: no such file"),
    ("stages = [\n", "not a TOML file"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_bad_spec_is_refused(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(SCMCError, match=message.replace("(", r"\(").replace("[", r"\[")):
        read_spec(path)


def test_bad_spec_one_line_exit_2(tmp_path):
    """Through the command: one line naming the file and the key, exit 2, nothing written."""
    path = write(tmp_path, UNDULOID.replace("neck = 0.3", "neck = 0.3\nwaist = 2"))
    res = run_cli("sweep", str(path), "-o", str(tmp_path / "out"))
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr
    assert res.stderr.startswith(f"scmc-fab: error: {path}: generate.waist: unknown option")
    assert not (tmp_path / "out").exists()
    empty = write(tmp_path, UNDULOID.replace("[0.2, 0.3, 0.4]", "[]"), "empty.toml")
    res = run_cli("sweep", str(empty), "-o", str(tmp_path / "out"))
    assert (res.returncode, res.stderr.count("\n")) == (2, 1)
    assert "axes.generate.neck: empty axis" in res.stderr


def test_unreachable_scheduler_one_line_exit_2(tmp_path):
    """A port nobody listens on (bound, then closed) on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    path = write(tmp_path, UNDULOID)
    res = run_cli("sweep", str(path), "-o", str(tmp_path / "out"), "--scheduler", f"tcp://127.0.0.1:{port}")
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr
    assert f"cannot reach the scheduler tcp://127.0.0.1:{port}" in res.stderr
    assert not (tmp_path / "out").exists()   # refused before anything is written


def test_parse_spec_rejects_unknown_top_key(tmp_path):
    with pytest.raises(SCMCError, match="colour: unknown key"):
        parse_spec({"stages": ["generate"], "colour": "red"}, tmp_path / "s.toml")


def test_folder_of_another_kind_is_refused(tmp_path):
    """An export folder (the tool's marker, another kind) is not taken for a sweep."""
    folder = tmp_path / "export"
    folder.mkdir()
    (folder / ".scmc-fab").write_text('{"written_by": "scmc-fab", "kind": "export"}\n')
    res = run_cli("sweep", str(write(tmp_path, UNDULOID)), "-o", str(folder), "--serial")
    assert (res.returncode, res.stderr.count("\n")) == (2, 1)
    assert "scmc-fab wrote it, but not as a sweep folder" in res.stderr
    assert sorted(p.name for p in folder.iterdir()) == [".scmc-fab"]


def test_daemonic_worker_is_told_how_to_start(tmp_path):
    """A daemonic process may not fork the export's writers: the variant is not written (it
    is lost, not failed, so --resume runs it again) and the error says how to start the
    workers instead of multiprocessing's assertion."""
    import multiprocessing

    from fabrication.sweep.variant import WorkerUnfit, run_variant

    spec = read_spec(write(tmp_path, UNDULOID.replace('stages = ["generate", "check"]',
                                                      'stages = ["generate", "export"]')))
    task = plan(spec, {})[0]
    (tmp_path / "out" / "variants").mkdir(parents=True)
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()

    def child() -> None:
        try:
            run_variant(task, None, {}, str(tmp_path / "out"))
            queue.put("no error")
        except WorkerUnfit as exc:
            queue.put(str(exc))

    proc = ctx.Process(target=child, daemon=True)
    proc.start()
    message = queue.get(timeout=120)
    proc.join(timeout=60)
    assert message.startswith("export forks processes") and "--no-nanny" in message
    assert not any((tmp_path / "out" / "variants").iterdir())


def test_scheduler_address_dask_cannot_parse(tmp_path):
    res = run_cli("sweep", str(write(tmp_path, UNDULOID)), "-o", str(tmp_path / "out"),
                  "--scheduler", "nonsense://x")
    assert (res.returncode, res.stderr.count("\n")) == (2, 1)
    assert "cannot reach the scheduler nonsense://x: ValueError: unknown address scheme" in res.stderr


def test_the_documented_spec_parses():
    """The SPEC of docs/sweep.md, read as if it stood in docs/: 4 x 8 variants."""
    import tomllib

    text = (ROOT / "docs" / "sweep.md").read_text(encoding="utf-8")
    block = text.split("```toml\n", 1)[1].split("```", 1)[0]
    spec = parse_spec(tomllib.loads(block), ROOT / "docs" / "sweep.toml")
    assert spec.axes["generate.edge_length"] == [0.2, 0.22, 0.24, 0.26, 0.28, 0.3, 0.32, 0.34]
    assert len(spec.variants()) == 32 and spec.inputs["inflate.boundary"].is_file()
    assert spec.stages == ("inflate", "generate", "check", "export") and spec.keep == ("export",)
