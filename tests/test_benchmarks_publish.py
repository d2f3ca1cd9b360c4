"""benchmarks/publish.py: a benchmark's section of docs/benchmarks.md replaced in place."""

from __future__ import annotations

import importlib.util
from datetime import datetime, timezone
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("benchmarks_publish", ROOT / "benchmarks" / "publish.py")
publish_module = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(publish_module)
publish = publish_module.publish

WHEN = datetime(2026, 1, 2, 3, 4, tzinfo=timezone.utc)


def test_missing_page_is_created(tmp_path: Path) -> None:
    page = tmp_path / "benchmarks.md"
    publish("odcp_scaling", "cells  s\n25x25  0.06\n", page, when=WHEN, where="2 cores, load 0.10")
    text = page.read_text(encoding="utf-8")
    assert text.startswith("# Benchmarks\n")
    assert text.count("<!-- benchmark: odcp_scaling -->") == 1
    assert text.count("<!-- /benchmark: odcp_scaling -->") == 1
    assert "Measured 2026-01-02 03:04 UTC on 2 cores, load 0.10" in text
    assert "25x25  0.06" in text


def test_second_publish_replaces_and_keeps_other_sections(tmp_path: Path) -> None:
    page = tmp_path / "benchmarks.md"
    page.write_text("# Benchmarks\n\nIntro kept.\n\n## nesting\n\n<!-- benchmark: nesting -->\nold table\n"
                    "<!-- /benchmark: nesting -->\n\n## after\n\nTail kept.\n", encoding="utf-8")
    publish("inflate", "first inflate table", page, when=WHEN, where="m")
    publish("nesting", "new nesting table", page, when=WHEN, where="m")
    publish("nesting", "newer nesting table", page, when=WHEN, where="m")
    publish("inflate", "second inflate table", page, when=WHEN, where="m")
    text = page.read_text(encoding="utf-8")
    for kept in ("Intro kept.", "## nesting", "## after", "Tail kept.", "newer nesting table",
                 "second inflate table"):
        assert kept in text
    for gone in ("old table", "new nesting table\n", "first inflate table"):
        assert gone not in text
    assert text.count("<!-- benchmark: nesting -->") == 1
    assert text.count("<!-- benchmark: inflate -->") == 1
    assert text.index("newer nesting table") < text.index("Tail kept.") < text.index("second inflate")
    assert [p.name for p in tmp_path.iterdir()] == ["benchmarks.md"]   # no temporary file left


def test_default_machine_line_has_cores_and_load(tmp_path: Path) -> None:
    page = tmp_path / "b.md"
    publish("sweep", "t", page)
    line = next(s for s in page.read_text(encoding="utf-8").splitlines() if s.startswith("Measured"))
    assert "cores" in line and "load average" in line


def test_unpaired_markers_and_bad_names_are_refused(tmp_path: Path) -> None:
    page = tmp_path / "b.md"
    page.write_text("<!-- benchmark: nesting -->\nno end marker\n", encoding="utf-8")
    with pytest.raises(ValueError, match="unpaired"):
        publish("nesting", "t", page)
    assert page.read_text(encoding="utf-8") == "<!-- benchmark: nesting -->\nno end marker\n"
    with pytest.raises(ValueError, match="benchmark name"):
        publish("a b", "t", page)


def test_recording_keeps_what_is_printed(capsys) -> None:
    with publish_module.recording() as printed:
        print("a table", flush=True)
    assert printed.getvalue() == "a table\n"
    assert capsys.readouterr().out == "a table\n"
