"""Films from ``scmc-fab inflate`` taken into ``scmc-fab generate mesh``.

The umbilic at the centre of a window film follows from its symmetry: a film with n-fold
rotational symmetry about its centre has a Hopf differential Q dz² invariant under z ↦ e^{2πi/n} z,
so Q(z) = z^m (c + …) with m ≡ −2 (mod n): order 2 for the square (n = 4), order 1 for the
equilateral triangle (n = 3). The film's mesh is not symmetric, so the discrete order-2 zero
splits into two nearby simple zeros a few edges apart; they are one umbilic by the argument
principle on a loop around both.

Straight fixed wires lie in the film, so its normal curvature along them is 0 and
K = κ1 κ2 ≤ 0 there: a window film is anticlastic in a band along its wires, which the M+
route refuses in one line (folds are not implemented).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

from scmc.net.curvature import curvature
from scmc.net.surface import read_surface
from scmc.net.umbilics import find_umbilics

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "boundaries"


def inflate(tmp_path: Path, boundary: str, volume: float, edge: float) -> Path:
    out = tmp_path / f"{Path(boundary).stem}.ply"
    proc = run_cli("inflate", str(EXAMPLES / boundary), "--volume", repr(volume),
                   "--edge-length", repr(edge), "-o", str(out), "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.mark.parametrize("boundary, volume, order, span", [
    ("window.json", 1.0, 2, 2.0),        # square 2 × 2 m
    ("triangle.json", 0.3, 1, 2.0),      # equilateral, side 2 m, centroid at the origin
])
def test_window_film_has_its_symmetry_umbilic_at_the_centre(tmp_path, boundary, volume, order, span):
    film = read_surface(inflate(tmp_path, boundary, volume, 0.05))
    umb = find_umbilics(film, curvature(film))
    assert [u.order for u in umb] == [order]
    assert [u.valence for u in umb] == [4 + 2 * order]
    # on the axis: within 1.5 % of the span (the film's mesh is not symmetric)
    assert np.hypot(*umb[0].position[:2]) < 0.015 * span


def test_square_window_film_is_refused_as_anticlastic_along_its_wires(tmp_path):
    film = inflate(tmp_path, "window.json", 1.0, 0.1)
    out = tmp_path / "mesh.json"
    proc = run_cli("generate", "mesh", str(film), "--edge-length", "0.25", "--max-h-spread", "0.3",
                   "-o", str(out), "--no-preview", "-q")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "anticlastic" in lines[0] and lines[0].startswith("scmc-fab: error:")
    assert not out.exists()
