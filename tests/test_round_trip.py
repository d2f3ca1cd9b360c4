"""Films from ``scmc-fab inflate`` taken into ``scmc-fab generate mesh``.

The umbilic at the centre of a window film follows from its symmetry: a film with n-fold
rotational symmetry about its centre has a Hopf differential Q dz² invariant under z ↦ e^{2πi/n} z,
so Q(z) = z^m (c + …) with m ≡ −2 (mod n): order 2 for the square (n = 4), order 1 for the
equilateral triangle (n = 3). The film's mesh is not symmetric, so the discrete order-2 zero
splits into two nearby simple zeros a few edges apart; they are one umbilic by the argument
principle on a loop around both.

Straight fixed wires lie in the film, so its normal curvature along them is 0 and
K = κ1 κ2 ≤ 0 there: a window film is anticlastic in a band along its wires, and by default
it takes the whole-film route (one S-CMC through the folds). With ``--hopf-fit`` the Hopf
differential is fitted as a symmetric holomorphic polynomial and the net covers the film's
synclastic core: it must carry the singular node the symmetry prescribes, have the symmetry,
pass ``check``, and go through ``export`` and ``nest``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from oracles import faces_inside_outline, faces_over_outline, panel_faces
from conftest import run_cli

import json

from scmc.net import DEFAULT_MAX_H_SPREAD
from scmc.net.curvature import cmc_report, curvature
from scmc.net.hopf import boundary_symmetry, net_symmetry
from scmc.net.trisurface import read_surface
from scmc.net.umbilics import find_umbilics

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "boundaries"


def inflate(tmp_path: Path, boundary: str, volume: float, edge: float) -> Path:
    out = tmp_path / f"{Path(boundary).stem}.ply"
    proc = run_cli("inflate", str(EXAMPLES / boundary), "--volume", repr(volume),
                   "--edge-length", repr(edge), "-o", str(out), "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="module")
def inflated(tmp_path_factory):
    """``inflate`` run once per boundary, volume and edge length in this module (the same
    command line gives the same film); the tests only read the PLY."""
    done: dict[tuple[str, float, float], Path] = {}

    def film(boundary: str, volume: float, edge: float) -> Path:
        key = (boundary, volume, edge)
        if key not in done:
            done[key] = inflate(tmp_path_factory.mktemp("film"), boundary, volume, edge)
        return done[key]

    return film


@pytest.mark.parametrize("boundary, volume, order, span", [
    ("window.json", 1.0, 2, 2.0),        # square 2 × 2 m
    ("triangle.json", 0.3, 1, 2.0),      # equilateral, side 2 m, centroid at the origin
])
def test_window_film_has_its_symmetry_umbilic_at_the_centre(inflated, boundary, volume, order, span):
    film = read_surface(inflated(boundary, volume, 0.05))
    umb = find_umbilics(film, curvature(film))
    assert [u.order for u in umb] == [order]
    assert [u.valence for u in umb] == [4 + 2 * order]
    # on the axis: within 1.5 % of the span (the film's mesh is not symmetric)
    assert np.hypot(*umb[0].position[:2]) < 0.015 * span


@pytest.mark.parametrize("boundary, options", [
    ("window.json", ["--volume", "1.0", "--edge-length", "0.1"]),
    ("window.json", ["--volume", "1.0", "--edge-length", "0.035"]),
    ("triangle.json", ["--volume", "0.3", "--edge-length", "0.1"]),
    ("triangle.json", ["--volume", "0.3", "--edge-length", "0.035"]),
    ("courtyard-quarter.json", ["--height", "8", "--edge-length", "1.0"]),
])
def test_inflate_films_are_cmcs_to_the_default_spread(tmp_path, boundary, options):
    """inflate solves ∇A = 2H ∇V at every interior vertex, so the disc-averaged H is its H to
    the PLY's rounding, far inside the default (the 2-ring fit's H varies by 10–19 % on them)."""
    out = tmp_path / f"{Path(boundary).stem}.ply"
    proc = run_cli("inflate", str(EXAMPLES / boundary), *options, "-o", str(out), "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    film = read_surface(out)
    rep = cmc_report(film, curvature(film))
    assert rep.spread < 0.05 * DEFAULT_MAX_H_SPREAD and rep.spread_max < 0.05 * DEFAULT_MAX_H_SPREAD
    # the film's own H (the solver's Lagrange multiplier / 2)
    H = json.loads(out.with_suffix(".json").read_text())["mean_curvature"]
    assert rep.H_disc == pytest.approx(H, rel=1e-3)


def test_square_window_film_by_default_is_one_folded_scmc_that_exports_and_nests(tmp_path):
    """Anticlastic along its wires, the film takes the whole-film route: one valence-8 node (the
    square's symmetry, not assumed by the route), both curvature signs, check passes, and the
    S-CMC goes through export and nest with the fold panels."""
    film = inflate(tmp_path, "window.json", 1.0, 0.07)
    out = tmp_path / "mesh.json"
    proc = run_cli("generate", "mesh", str(film), "--edge-length", "0.12", "-o", str(out),
                   "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    net = doc["meta"]["net"]
    assert net["route"] == "whole-film"
    assert net["valences"] == {"4": net["valences"]["4"], "8": 1}
    sign = np.array(doc["curvature_sign"])
    assert (sign < 0).any() and (sign > 0).any()
    assert 1 - net["uncovered_fraction"] > 0.9
    proc = run_cli("check", str(out))
    assert proc.returncode == 0 and "FAIL" not in proc.stdout
    exp = tmp_path / "export"
    proc = run_cli("export", str(out), "--out", str(exp), "--beam-height", "0.02",
                   "--beam-width", "0.008", "--formats", "step,dxf", "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    # cut at the wire: glass for every face inside it, none beyond it, edge beams along it
    V, F, outline = np.array(doc["vertices"]), np.array(doc["faces"]), doc["meta"]["wires"]["outline"]
    over = set(np.flatnonzero(faces_over_outline(V, F, outline)).tolist())
    inside = set(np.flatnonzero(faces_inside_outline(V, F, outline)).tolist())
    glass = panel_faces(exp)
    assert inside <= glass <= over and len(over) < len(F)
    assert "EB" in (exp / "schedule.csv").read_text()
    nest = tmp_path / "nest"
    proc = run_cli("nest", str(exp), "--out", str(nest), "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    assert len((nest / "nesting.csv").read_text().strip().splitlines()) == len(glass) + 1


def hopf_mesh(tmp_path: Path, film: Path, edge: float) -> tuple[Path, dict]:
    out = tmp_path / f"{film.stem}-mesh.json"
    proc = run_cli("generate", "mesh", str(film), "--edge-length", repr(edge), "--hopf-fit",
                   "-o", str(out), "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(out.read_text())


@pytest.mark.parametrize("boundary, volume, n, max_distance", [
    ("window.json", 1.0, 4, 0.015),      # measured 1.35 % of the span, at the valence-8 node
    ("triangle.json", 0.3, 3, 0.008),    # measured 0.51 %
])
def test_window_film_to_a_checked_symmetric_scmc(inflated, tmp_path, boundary, volume, n, max_distance):
    film = inflated(boundary, volume, 0.05)
    mesh_path, doc = hopf_mesh(tmp_path, film, 0.1)
    meta = doc["meta"]
    m = n - 2
    net = meta["net"]
    assert net["route"] == "hopf-fit" and net["symmetry"] == n
    # one singular node of valence 4 + 2m, at the centre; the data agree with the order
    assert net["valences"] == {"4": net["valences"]["4"], str(4 + 2 * m): 1}
    assert [u["order"] for u in net["umbilics"]] == [m]
    assert np.hypot(*net["umbilics"][0]["position"][:2]) < 1e-9
    assert net["hopf_fit"]["order_check"] < 0.01
    # the synclastic core: cells cut away, counted, and the uncovered part of the film
    assert net["cut_cells"] > 0 and 0.24 < net["uncovered_fraction"] < 0.8
    assert net["cells"] > 50
    # the net and M+ have the film's n-fold symmetry: nodes onto nodes, cells onto cells
    sym = boundary_symmetry(read_surface(film))
    X, Q = np.array(doc["vertices"]), np.array(doc["faces"])
    s = net_symmetry(X, Q, sym)
    assert s["bijective"] and s["cells_to_cells"] and s["max_displacement_over_edge"] < 0.5
    assert meta["distance_to_input"]["max_over_span"] < max_distance
    proc = run_cli("check", str(mesh_path))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "FAIL" not in proc.stdout


def test_square_film_finer_net_within_one_percent(inflated, tmp_path):
    """At twice the density the boundary angles from the fitted shape operator keep the ODCP
    feasible at the Hopf t (those from the film's normals do not), and M+ comes within 1 % of
    the span of the film (measured 0.68 %, at the valence-8 node)."""
    film = inflated("window.json", 1.0, 0.05)
    mesh_path, doc = hopf_mesh(tmp_path, film, 0.05)
    net = doc["meta"]["net"]
    assert net["valences"]["8"] == 1 and net["cells"] > 800
    t_hopf = np.sqrt(1 + net["step"] ** 2)
    assert doc["t"] == pytest.approx(t_hopf, rel=1e-12)
    assert doc["meta"]["distance_to_input"]["max_over_span"] < 0.01
    proc = run_cli("check", str(mesh_path))
    assert proc.returncode == 0 and "FAIL" not in proc.stdout


def test_triangle_film_exports_and_nests(tmp_path):
    film = inflate(tmp_path, "triangle.json", 0.3, 0.07)
    mesh_path, doc = hopf_mesh(tmp_path, film, 0.1)
    exp = tmp_path / "export"
    # a 2 m window: beams sized for it (the defaults are for a building)
    proc = run_cli("export", str(mesh_path), "--out", str(exp), "--beam-height", "0.03",
                   "--beam-width", "0.015", "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    assert len(list((exp / "panels").glob("P*.dxf"))) == len(doc["faces"])
    nest = tmp_path / "nest"
    proc = run_cli("nest", str(exp), "--out", str(nest), "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    rows = (nest / "nesting.csv").read_text().strip().splitlines()[1:]
    assert len(rows) == len(doc["faces"])


def test_hopf_fit_refuses_a_film_without_rotational_symmetry(tmp_path):
    boundary = tmp_path / "rectangle-wire.json"
    boundary.write_text(json.dumps({"format": "scmc-boundary", "version": 1, "units": "m",
                                    "curves": [[[-1, -0.5, 0], [1, -0.5, 0], [1, 0.5, 0], [-1, 0.5, 0]]]}))
    film = tmp_path / "rectangle.ply"
    proc = run_cli("inflate", str(boundary), "--volume", "0.2", "--edge-length", "0.1",
                   "-o", str(film), "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "mesh.json"
    proc = run_cli("generate", "mesh", str(film), "--edge-length", "0.2", "--hopf-fit",
                   "-o", str(out), "--no-preview", "-q")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "rotational symmetry" in lines[0]
    assert not out.exists()
