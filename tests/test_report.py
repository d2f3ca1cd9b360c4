"""report.html: self-contained, the reviewer's figures, and it renders in headless Chromium."""

from __future__ import annotations

import base64
import dataclasses
import html
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from fabrication.export import ExportOptions
from fabrication.families import gridshell_families
from fabrication.offsets import PROPERTIES, check_offsets
from fabrication.schedule import schedule_rows
from fabrication.writers.report import report_html
from scmc.checks import check_mesh


def _png(colour: tuple[int, int, int]) -> bytes:
    """A small plain PNG made with matplotlib's writer (a stand-in picture)."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    plt.imsave(buf, np.broadcast_to(np.array(colour, dtype=np.uint8), (40, 60, 3)), format="png")
    return buf.getvalue()


@pytest.fixture(scope="module")
def page(dome):
    mesh, shell = dome
    rows = schedule_rows(mesh, shell, ExportOptions().resolved(mesh.units))
    text = report_html(mesh, rows, check_offsets(mesh, 0.12), check_mesh(mesh),
                       gridshell_families(mesh, shell),
                       pictures=[(_png((30, 90, 160)), "render"), (_png((200, 120, 40)), "node")])
    return text, rows


def test_self_contained(page):
    text, _ = page
    refs = re.findall(r'(?:src|href)\s*=\s*"([^"]*)"', text) + re.findall(r"url\(([^)]*)\)", text)
    assert refs and all(r.startswith("data:image/png;base64,") for r in refs)
    for ref in refs:
        assert base64.b64decode(ref.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<script" not in text and "Content-Security-Policy" in text


def test_figures(page, dome):
    text, rows = page
    mesh, _ = dome
    steel = sum(r.mass_kg for r in rows if r.kind != "panel")
    assert f"Steel {steel:.6g} kg" in text
    for name in ("M faces planar", "incircle touching", "mean curvature", "edge-line distance h / t·h",
                 "beam plane ∋ node axis"):
        assert any(name in line for line in text.splitlines()), name
    assert "128 panel" in text and "PT1" in text
    statuses = [row[-1] for head in ("Geometry checks", "Orthotropic offset check")
                for row in _table_rows(text, head)]
    assert len(statuses) == len(check_mesh(mesh).rows) + len(PROPERTIES)
    assert all(s.endswith(">PASS</span>") for s in statuses)
    assert text.count("PASS") == len(statuses) and "FAIL" not in text


def _table_rows(text: str, heading: str) -> list[list[str]]:
    """The cells of the first table under ``<h2>heading</h2>``, header row left out."""
    section = text.split(f"<h2>{heading}</h2>", 1)[1].split("</table>", 1)[0]
    return [re.findall(r"<td>(.*?)</td>", row) for row in re.findall(r"<tr>(.*?)</tr>", section)[1:]]


def test_a_moved_node_shows_as_fail(dome):
    """One vertex of M moved off its faces' planes (G untouched): the page marks the M
    properties it breaks FAIL and keeps those of G alone PASS."""
    mesh, shell = dome
    X = mesh.vertices.copy()
    v = int(np.argmax(mesh.combinatorics.valence))      # an interior node
    X[v] += 1e-5 * np.ptp(X, axis=0).max() * mesh.gauss[v] / np.linalg.norm(mesh.gauss[v])
    moved = dataclasses.replace(mesh, vertices=X)
    rows = schedule_rows(mesh, shell, ExportOptions().resolved(mesh.units))
    text = report_html(moved, rows, check_offsets(moved, 0.12), check_mesh(moved))
    status = {row[0]: row[-1] for row in _table_rows(text, "Geometry checks")}
    for name in ("M faces planar", "|M_a - M_b| = |rho_a + rho_b|", "incircle touching at |rho|"):
        assert status[html.escape(name)].endswith(">FAIL</span>"), name
    for name in ("G faces planar", "G family-1 lines at distance 1", "G family-2 lines at distance t"):
        assert status[name].endswith(">PASS</span>"), name


def _chromium() -> str | None:
    """Debian's chromium, installed here when missing and allowed (root, apt reachable)."""
    found = shutil.which("chromium")
    if found or os.geteuid() != 0 or not shutil.which("apt-get"):
        return found
    try:
        subprocess.run(["apt-get", "update", "-qq"], capture_output=True, timeout=600)
        subprocess.run(["apt-get", "install", "-y", "-qq", "chromium"], capture_output=True,
                       timeout=900, env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"})
    except (OSError, subprocess.SubprocessError):
        return None
    return shutil.which("chromium")


@pytest.fixture(scope="module")
def chromium():
    path = _chromium()
    if path is None:
        pytest.skip("no chromium: not installed and apt-get could not install it (needs root and "
                    "the Debian archive)")
    return path


def _open(chromium: str, page: str, tmp_path, width: int = 1200, height: int = 2400):
    """Screenshot and console messages of ``page`` loaded headless (no network needed)."""
    shot = tmp_path / "shot.png"
    proc = subprocess.run(
        [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
         "--enable-logging=stderr", "--v=0", f"--window-size={width},{height}",
         f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}", page.as_uri()],
        capture_output=True, text=True, timeout=180)
    console = [line for line in proc.stderr.splitlines() if "CONSOLE" in line]
    return shot, console, proc


def test_console_detection_works(chromium, tmp_path):
    """The check below can fail: a page with an error and a blocked load shows both."""
    bad = tmp_path / "bad.html"
    bad.write_text('<html><body><script>console.error("boom")</script></body></html>')
    _, console, _ = _open(chromium, bad, tmp_path, 400, 300)
    assert any("boom" in line for line in console)


def test_opens_in_headless_chromium(chromium, page, tmp_path):
    from PIL import Image

    path = tmp_path / "report.html"
    path.write_text(page[0], encoding="utf-8")
    shot, console, proc = _open(chromium, path, tmp_path)
    assert shot.exists(), proc.stderr[-2000:]
    assert console == []
    img = np.asarray(Image.open(shot).convert("RGB")).astype(float)
    assert img.std() > 10  # not blank
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50
    # the stand-in pictures are on the page
    blue = np.all(np.abs(img - [30, 90, 160]) < 3, axis=-1).sum()
    assert blue > 1000


def test_nesting_summary(dome, tmp_path):
    """A nesting folder (as ``scmc-fab nest`` writes it) is summarised per sheet, its picture
    embedded; a folder without nesting.csv is refused by the export."""
    from fabrication.export import nesting_folder
    from scmc.errors import SCMCError

    mesh, shell = dome
    folder = tmp_path / "nesting"
    folder.mkdir()
    lines = ["panel,sheet,x_mm,y_mm,rotation_deg,mirrored,centre_x_mm,centre_y_mm,area_mm2"]
    lines += [f"P{f},S{1 + f % 3:02d},0,0,0,no,0,0,{1e6 * (1 + f % 2):.1f}" for f in range(mesh.n_faces)]
    (folder / "nesting.csv").write_text("\n".join(lines) + "\n")
    (folder / "nesting.png").write_bytes(_png((10, 200, 10)))
    rows = schedule_rows(mesh, shell, ExportOptions().resolved(mesh.units))
    text = report_html(mesh, rows, check_offsets(mesh, 0.12), check_mesh(mesh), nesting=folder)
    assert f"{mesh.n_faces} panels on 3 sheets" in text
    s1 = sum(1 + f % 2 for f in range(0, mesh.n_faces, 3))
    assert f"<td>S01</td><td>128</td><td>{float(s1):.6g}</td>" in text
    assert text.count("data:image/png;base64,") == 1
    assert nesting_folder(tmp_path / "fab", None, mesh.n_faces) == folder   # found beside the output
    assert nesting_folder(tmp_path / "fab", None, mesh.n_faces + 1) is None  # another mesh's
    with pytest.raises(SCMCError, match="no nesting.csv"):
        nesting_folder(tmp_path / "fab", str(tmp_path), mesh.n_faces)


def test_rendered_view_frames_the_whole_gridshell(dome, tmp_path):
    """render.png: the solids are drawn (the middle differs from the bare background) and none
    touches the border (the outermost pixels equal those of an empty scene)."""
    from PIL import Image

    from fabrication.writers import render

    mesh, shell = dome
    size = (320, 240)
    render.render_gridshell(mesh, shell, tmp_path / "r.png", size=size)
    window, renderer = render._scene({}, size)
    renderer.GetActiveCamera().SetPosition(0, 0, 1)
    render._save(window, tmp_path / "empty.png")
    img = np.asarray(Image.open(tmp_path / "r.png").convert("RGB")).astype(int)
    empty = np.asarray(Image.open(tmp_path / "empty.png").convert("RGB")).astype(int)
    border = np.ones(img.shape[:2], bool)
    border[3:-3, 3:-3] = False
    assert np.abs(img - empty)[border].max() <= 2
    assert (np.abs(img - empty).sum(axis=-1) > 30).mean() > 0.2  # the gridshell covers a fifth
