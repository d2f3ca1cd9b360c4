"""The full annulus: how far the S-CMC gets on a courtyard roof around an off-axis drum.

Step by step, each measured (docs/annulus.md explains the figures):

1. the film of examples/boundaries/annulus-offset.json (73 x 97 m, drum 44 m across, 4 m up,
   its centre 4 m east and 3 m north), by `inflate`'s library call;
2. its chart: the Laurent fit of Q, the winding of Q along the drum wire and along loops
   farther out, the zeros in the annulus, the period √H ∮ √Q dz around the hole and the grid
   vector it rounds to for a few cell sizes;
3. the ODCP on a periodic net: a closed unduloid ring (the one periodic CMC net known in
   closed form), then the film's own net, traced with its cut from the drum to the outer
   wire: its residual, and the two periods around the hole it leaves open;
4. closing: the ring by t (secant iteration), a ring whose boundary angles break the
   symmetry (what a generic hole leaves open), and the film's net by t and 26 smooth modes
   of its boundary's chord targets (Gauss–Newton), then moved towards the film with the seam
   kept closed, with `check` at 1e-9 and the distance of the S-CMC to the film.

    python benchmarks/annulus.py [--film-edge 1.0] [--cells 2 4]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from scmc.film import read_boundary
from scmc.film.solve import solve_film
from scmc.gauss_map import boundary_angles, initial_radii
from scmc.net import annulus as an
from scmc.net.cone_net import locate_z
from scmc.net.conformal import conformal_map
from scmc.net.curvature import curvature
from scmc.net.trisurface import surface_from_arrays
from scmc.odcp import solve_odcp

ROOT = Path(__file__).resolve().parent.parent
DRUM = np.array([4.0, 3.0])          # the drum's axis in plan
VOLUME = 16000.0                     # twice the half model's 8000 m³ (docs/whole-films.md)


def row(*cells) -> None:
    print("| " + " | ".join(str(c) for c in cells) + " |")


def step_film(edge: float):
    t0 = time.perf_counter()
    f = solve_film(read_boundary(ROOT / "examples" / "boundaries" / "annulus-offset.json"),
                   volume=VOLUME, edge_length=edge)
    surf = surface_from_arrays(f.x, f.faces, units="m", source="annulus-offset")
    row("1 film", f"edge {edge} m", f"{surf.n_faces} triangles", f"H = {f.mean_curvature:.6g} /m",
        f"rise {np.ptp(f.x[:, 2]):.2f} m", f"{time.perf_counter() - t0:.1f} s")
    return surf


def step_chart(surf, cells: list[float]):
    curv = curvature(surf)
    H = float(np.median(curv.H_vertex))
    z = conformal_map(surf)
    outer, inner = an.hole_loops(surf, z)
    fit = an.fit_laurent(surf, curv, z, inner)
    row("2 Laurent fit", f"{len(fit.coef)} terms, powers {fit.powers.min()}..{fit.powers.max()}",
        f"residual {100 * fit.residual_rms:.2f} %", "", "", "")
    zs = an.zeros_in_annulus(fit, z[outer], z[inner])
    for r in zs:
        f, b = locate_z(surf, z, r)
        p = b @ surf.vertices[surf.faces[f]]
        row("2 zero", f"({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m",
            f"{np.hypot(*(p[:2] - DRUM)) - 22:.2f} m from the drum wire (in plan)", "", "", "")
    wi, wo = an.loop_winding(fit.Q, z[inner]), an.loop_winding(fit.Q, z[outer])
    row("2 winding of Q", f"drum wire {wi}", f"outer wire {wo}", f"zeros {len(zs)} (= {wo} − ({wi}))", "", "")
    for k in (0, 1, 2, 4, 6):
        lp = an.level_loop(surf, z, inner, k) if k else inner
        P, sign = an.loop_period(fit.Q, z[lp])
        row(f"2 loop {k} rows out", f"winding {an.loop_winding(fit.Q, z[lp])}",
            f"√Q comes back ×{sign:+d}", f"√H P = {np.sqrt(H) * P:.5f}", "", "")
    return surf, curv, fit, z, inner, H


def step_period(surf, fit, z, inner, H, cells: list[float]):
    lp = an.level_loop(surf, z, inner, 4)
    P = np.sqrt(H) * an.loop_period(fit.Q, z[lp])[0]
    for L in cells:
        eps = an.chart_step(surf, fit, z, H, L)
        (a, b), rest = an.grid_vector(P, eps)
        row("2 grid vector", f"cells {L} m (ε = {eps:.5f})", f"P/ε = {P / eps:.3f}", f"round ({a}, {b})",
            f"|P/ε − round| = {rest:.3f} cells", f"{rest / abs(P / eps):.2e} of |P|")


def step_ring(around: int = 24, along: int = 6, neck: float = 0.3):
    cyl, X, N, eps, q = an.unduloid_ring(neck, around, along)
    phi, r0 = boundary_angles(cyl.mesh, N), initial_radii(cyl.mesh, N)
    t = float(np.sqrt(1 + q * eps ** 2))
    res = solve_odcp(cyl.mesh, t, phi, r0).require()
    rp = an.ring_periods(cyl, res.packing)
    row("3 ODCP on a ring", f"unduloid a = {neck}, {around} x {along} cells", f"t = {t:.9f} (smooth)",
        f"‖F‖∞ = {res.residual:.1e} in {res.iterations} its", f"holonomy {np.linalg.norm(rp.holonomy):.3e} rad",
        f"period {np.linalg.norm(rp.period) / rp.span:.2e} of the span")
    tc, hist = an.close_ring_by_t(cyl, phi, r0, t)
    rp = an.ring_periods(cyl, solve_odcp(cyl.mesh, tc, phi, r0).require().packing)
    row("4 ring closed by t", f"t = {tc:.12f}", f"{len(hist)} solves", "",
        f"holonomy {np.linalg.norm(rp.holonomy):.1e} rad",
        f"period {np.linalg.norm(rp.period) / rp.span:.1e} of the span")
    # break the symmetry: one boundary's angles with a cos v mode, as an off-axis drum would
    bottom = np.isin(np.arange(cyl.mesh.n_vertices), cyl.original[cyl.ij[:, 1] == 0])
    v = 2 * np.pi * (np.arange(cyl.mesh.n_vertices) // (along + 1)) / around
    for delta in (1e-3, 1e-2):
        phi2 = np.where(bottom, phi + delta * np.cos(v), phi)
        res = solve_odcp(cyl.mesh, tc, phi2, r0).require()
        rp = an.ring_periods(cyl, res.packing)
        row("4 ring, Φ + δ cos v on one end", f"δ = {delta:g}", f"‖F‖∞ = {res.residual:.1e}", "",
            f"holonomy {np.round(rp.holonomy, 6).tolist()} rad",
            f"period {np.round(rp.period / rp.span, 6).tolist()} of the span")


def figure(mesh, dist, span: float, path: Path) -> None:
    """The closed S-CMC in plan, each face by its nodes' mean distance to the film, with the
    wires and the nodes of valence 6 (the cones)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    b = json.loads((ROOT / "examples" / "boundaries" / "annulus-offset.json").read_text())
    fig, ax = plt.subplots(figsize=(6.4, 8))
    polys = PolyCollection(mesh.vertices[mesh.faces][:, :, :2], array=100 * dist[mesh.faces].mean(1) / span,
                           cmap="viridis", edgecolors="k", linewidths=0.2)
    ax.add_collection(polys)
    for c in b["curves"]:
        c = np.array(c + c[:1])
        ax.plot(c[:, 0], c[:, 1], "r-", lw=1)
    val = mesh.combinatorics.valence
    cone = mesh.vertices[val >= 6]
    ax.plot(cone[:, 0], cone[:, 1], "wo", ms=5, mec="k")
    fig.colorbar(polys, ax=ax, shrink=0.6, label="distance to the film (% of the span)")
    ax.set_aspect("equal")
    ax.set_title("closed S-CMC round the off-axis drum (plan)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def step_film_net(surf, cells: float, picture: Path | None = None):
    from scmc.checks import check_mesh
    from scmc.net import annulus_net

    t0 = time.perf_counter()
    curv = curvature(surf)
    H = float(np.median(curv.H_vertex))
    net = annulus_net.annulus_net(surf, curv, H, cells)
    m = net.mesh
    c = np.array(net.info["through"][0]) / net.step
    row(f"3 film net, {cells} m cells", f"{m.n_vertices} nodes, {m.n_faces} cells",
        f"χ = {m.n_vertices - m.n_edges + m.n_faces}, {len(m.boundary_loops)} boundary loops",
        f"valence ≥ 6: {int(np.sum(m.valence >= 6))}",
        f"cut drum → wire: w ↦ {net.info['transitions'][-1]:+d}w + ε({c[0]:.9g}, {c[1]:.9g})",
        f"{time.perf_counter() - t0:.1f} s")
    out = annulus_net.close_seam(net, H)
    _, d0, _, c0 = annulus_net.closed_scmc(net, out.first, H)
    f0 = annulus_net.seam_residual(m, out.first, out.seam)
    row(f"3 film ODCP, {cells} m cells", "chords held (whole-film route)", f"t = {net.t:.9f}",
        f"‖F‖∞ ≤ {out.odcp_residual_max:.1e} over {out.solves} solves",
        f"holonomy {np.linalg.norm(f0[:3]):.3e} rad, layout closure {c0:.2e}",
        f"nodes off the film (tree-integrated M): max {100 * d0.max() / surf.span:.2f} %")
    mesh, dist, mismatch, closure = annulus_net.closed_scmc(net, out.packing, H)
    row(f"4 film closed, {cells} m cells", f"{len(out.history) - 1} Gauss–Newton steps, t = {out.t:.9f}",
        f"largest mode {np.max(np.abs(out.unknowns[1:])):.3f} (log chord)",
        f"layout closure {closure:.1e}, M over every edge {mismatch / surf.span:.1e} of the span",
        f"check 1e-9: {'yes' if check_mesh(mesh).ok else 'NO'}",
        f"off the film: max {100 * dist.max() / surf.span:.2f} %, median {100 * np.median(dist) / surf.span:.2f} % "
        f"({time.perf_counter() - t0:.1f} s)")
    for norm in (2, 8):
        fit = annulus_net.fit_closed(net, H, out, surf.span, norm=norm)
        mesh, dist, mismatch, closure = annulus_net.closed_scmc(net, fit.packing, H)
        if picture is not None and norm == 8:
            figure(mesh, dist, surf.span, picture)
        row(f"4 film closed and fitted ({norm}-norm), {cells} m cells", f"{len(fit.history) - 1} steps",
            f"largest mode {np.max(np.abs(fit.unknowns[1:])):.3f} (log chord)",
            f"layout closure {closure:.1e}, M over every edge {mismatch / surf.span:.1e} of the span",
            f"check 1e-9: {'yes' if check_mesh(mesh).ok else 'NO'}",
            f"off the film: max {100 * dist.max() / surf.span:.2f} %, median {100 * np.median(dist) / surf.span:.2f} % "
            f"({time.perf_counter() - t0:.1f} s)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--film-edge", type=float, default=1.0, help="inflate's edge length (m)")
    ap.add_argument("--cells", type=float, nargs="+", default=[2.0, 4.0], help="the nets' cells (m)")
    ap.add_argument("--figure", type=Path, help="write the first net's closed S-CMC in plan here (PNG)")
    args = ap.parse_args()
    row("step", "", "", "", "", "")
    row(*["---"] * 6)
    surf = step_film(args.film_edge)
    surf, curv, fit, z, inner, H = step_chart(surf, [])
    step_period(surf, fit, z, inner, H, [1.0, 2.0, 4.0])
    step_ring()
    for k, cells in enumerate(args.cells):
        step_film_net(surf, cells, args.figure if k == 0 else None)


if __name__ == "__main__":
    main()
