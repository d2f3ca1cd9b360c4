"""Outline CSVs and nest options a user can get wrong: each refused with one line naming what
is wrong and where (exit 2, no traceback, nothing written), or read as meant."""

from __future__ import annotations

import pytest

from conftest import run_cli
from scmc.errors import SCMCError
from fabrication.nesting import read_outline_csv

SQUARE = [(0, 0), (500, 0), (500, 500), (0, 500)]


def rows(name: str, pts=SQUARE, dx: float = 0.0) -> str:
    return "".join(f"{name},{x + dx},{y}\n" for x, y in pts)


def one_line_error(res, *needles: str) -> str:
    assert res.returncode == 2, (res.returncode, res.stderr)
    assert "Traceback" not in res.stderr and "Warning" not in res.stderr, res.stderr
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("scmc-fab") and "error: " in lines[0], \
        res.stderr
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


def test_interleaved_rows_of_one_name_are_refused(tmp_path):
    """Two panels named A (rows 2-5 and 10-13) would merge into one 8-vertex outline."""
    path = tmp_path / "o.csv"
    path.write_text("panel,x_mm,y_mm\n" + rows("A") + rows("B", dx=900) + rows("A", dx=1800))
    with pytest.raises(SCMCError, match=r"o\.csv:10: panel A appears again \(its rows were "
                                        r"lines 2-5\)"):
        read_outline_csv(path)
    res = run_cli("nest", str(path), "-q", "--out", str(tmp_path / "n"))
    one_line_error(res, "o.csv:10", "panel A", "2-5")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.csv"]


def test_byte_order_mark_is_read(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_text("\ufeffpanel,x_mm,y_mm\n" + rows("A") + rows("B", dx=900),
                    encoding="utf-8")
    parts = read_outline_csv(path)
    assert [p.name for p in parts] == ["A", "B"]
    assert [p.area for p in parts] == pytest.approx([250000.0, 250000.0])


def test_csv_not_in_utf8_is_one_line(tmp_path):
    path = tmp_path / "latin.csv"
    path.write_bytes(("panel,x_mm,y_mm\n" + rows("A") + rows("Fenêtre", dx=900))
                     .encode("latin-1"))
    one_line_error(run_cli("nest", str(path), "-q", "--out", str(tmp_path / "n")),
                   "latin.csv", "not UTF-8")


def test_huge_field_is_one_line(tmp_path):
    path = tmp_path / "huge.csv"
    path.write_text("panel,x_mm,y_mm\n" + rows("A") + "B" * 200_000 + ",0,0\n")
    one_line_error(run_cli("nest", str(path), "-q", "--out", str(tmp_path / "n")), "huge.csv:6")


@pytest.mark.parametrize("option,value,needle", [
    ("--time-limit", "1e308", "time limit"),
    ("--time-limit", "nan", "time limit"),
    ("--seed", "-1", "seed"),
    ("--seed", str(2**64), "seed"),
    ("--evaluations", str(2**64), "evaluations"),
])
def test_out_of_range_options_are_one_line(tmp_path, option, value, needle):
    path = tmp_path / "o.csv"
    path.write_text("panel,x_mm,y_mm\n" + rows("A"))
    line = one_line_error(run_cli("nest", str(path), "-q", option, value, "--out",
                                  str(tmp_path / "n")), needle)
    assert len(line) < 200, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.csv"]
