"""``scmc-fab``: a thin command-line layer over the library API.

Every user error is an :class:`~scmc.errors.SCMCError`, printed as one line
``scmc-fab: error: …`` with its exit code (2 for bad input, 1 for a failed check).
Heavy imports (OCCT, matplotlib) happen inside the sub-commands so ``--help`` is fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from . import __version__
from .errors import SCMCError


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2 (usage errors are user errors)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {value}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a positive finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text}")
    return value


def _add_generate(sub: argparse._SubParsersAction) -> None:
    gen = sub.add_parser("generate", help="solve an S-CMC mesh for an analytic CMC surface",
                         description="Solve the orthogonal double circle packing of a CMC's "
                                     "Gauss map and write the S-CMC mesh (scmc-mesh JSON + PNG).")
    kinds = gen.add_subparsers(dest="surface", metavar="SURFACE", parser_class=_Parser)
    kinds.required = True
    und = kinds.add_parser("unduloid", help="patch of a Delaunay unduloid centred on a bulge",
                           description="Patch of M x N cells of step E (conformal curvature-line "
                                       "coordinates) on the Delaunay unduloid of mean curvature 1, "
                                       "axis z, centred on a bulge; scaled by S.")
    und.add_argument("--neck", type=float, required=True, metavar="A",
                     help="neck radius a of the unduloid at H = 1, in (0, 0.5)")
    und.add_argument("--cells", type=_positive_int, nargs=2, required=True, metavar=("M", "N"),
                     help="cells along the axis (M) and around it (N)")
    und.add_argument("--step", type=positive_float, required=True, metavar="E",
                     help="cell size ε in conformal coordinates (radians around the axis)")
    und.add_argument("--scale", type=positive_float, default=1.0, metavar="S",
                     help="scale factor s to real units: mean curvature becomes 1/s (default 1)")
    und.add_argument("--units", choices=("m", "mm"), default="m", help="length unit (default m)")
    und.add_argument("--t", type=float, default=None, metavar="T", dest="t",
                     help="ODCP constant t >= 1 (default sqrt(1 + q step^2), q = a - a^2, which "
                          "matches the smooth unduloid)")
    und.add_argument("--sheet", choices=("plus", "minus"), default="plus",
                     help="which S-CMC mesh to write: M+ (synclastic, default) or M-")
    und.add_argument("-o", "--output", required=True, metavar="MESH.json",
                     help="output scmc-mesh file; a PNG preview is written next to it")
    und.add_argument("--no-preview", action="store_true", help="do not write the PNG preview")
    und.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    und.set_defaults(func=_run_generate_unduloid)
    tri = kinds.add_parser("trinoid", help="S-CMC trinoid with three planar ends (the paper's Fig. 1)",
                           description="S-CMC trinoid: a fundamental piece between two symmetry "
                                       "planes with one planar end is solved and reflected into the "
                                       "whole surface (two valence-6 umbilics on the 3-fold axis).")
    _noid_options(tri)
    tri.set_defaults(func=_run_generate_noid, ends=3)
    noid = kinds.add_parser("noid", help="S-CMC n-noid with n planar ends (valence-2n umbilics)",
                            description="Like 'trinoid' for any number of ends n >= 2 (n = 4: "
                                        "valence-8 umbilics).")
    noid.add_argument("--ends", type=_positive_int, default=4, metavar="N",
                      help="number of ends n >= 2 (default 4)")
    _noid_options(noid)
    noid.set_defaults(func=_run_generate_noid)


def _noid_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cells", type=_positive_int, nargs=2, default=[8, 16], metavar=("M", "K"),
                   help="cells of the fundamental piece: M from the umbilic to the end, K around "
                        "the end from the top to the bottom umbilic (default 8 16)")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--end-angle", type=float, default=None, metavar="DEG",
                      help="angular radius of each end in the Gauss image, i.e. the angle between "
                           "the end plane and the surface normals along the end (default 30); "
                           "t is then solved for")
    size.add_argument("--t", type=float, default=None, metavar="T", dest="t",
                      help="ODCP constant t > 1 instead of the end angle, which is then solved for")
    p.add_argument("--scale", type=positive_float, default=1.0, metavar="S",
                   help="scale factor s to real units: mean curvature becomes 1/s (default 1)")
    p.add_argument("--units", choices=("m", "mm"), default="m", help="length unit (default m)")
    p.add_argument("--half", action="store_true",
                   help="keep the part above the equator: a dome on the plane z = 0 with one "
                        "umbilic node at its top (K must be even)")
    p.add_argument("-o", "--output", required=True, metavar="MESH.json",
                   help="output scmc-mesh file; a PNG preview is written next to it")
    p.add_argument("--no-preview", action="store_true", help="do not write the PNG preview")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")


def _run_generate_noid(args: argparse.Namespace) -> int:
    from .noid import generate_noid_file

    end_angle = 30.0 if args.end_angle is None and args.t is None else args.end_angle
    generate_noid_file(args.output, n_ends=args.ends, cells=tuple(args.cells), end_angle=end_angle,
                       t=args.t, scale=args.scale, units=args.units, half=args.half,
                       preview=not args.no_preview, progress=not args.quiet)
    return 0


def _run_generate_unduloid(args: argparse.Namespace) -> int:
    from .pipeline import generate_unduloid_file

    generate_unduloid_file(neck=args.neck, cells=tuple(args.cells), step=args.step,
                           scale=args.scale, units=args.units, sheet=args.sheet, t=args.t,
                           output=args.output, preview=not args.no_preview,
                           progress=not args.quiet)
    return 0


def _add_check(sub: argparse._SubParsersAction) -> None:
    chk = sub.add_parser("check", help="verify every invariant of an scmc-mesh file",
                         description="Recompute from the file alone every invariant of the "
                                     "scmc-mesh format and the discrete mean curvature; print a "
                                     "table; exit 1 if a property fails.")
    chk.add_argument("mesh", metavar="MESH.json")
    chk.add_argument("--tol", type=positive_float, default=1e-9,
                     help="relative tolerance (default 1e-9)")
    chk.add_argument("--beam-height", type=positive_float, default=None, metavar="H",
                     help="also run the orthotropic edge-offset check for beams of height H")
    chk.set_defaults(func=_run_check)


def _run_check(args: argparse.Namespace) -> int:
    from .checks import check_mesh
    from .io import read_scmc_mesh

    mesh = read_scmc_mesh(args.mesh)
    report = check_mesh(mesh, tol=args.tol)
    print(report.table())
    ok = report.ok
    if args.beam_height is not None:
        offset = importlib.import_module("fabrication.offsets")
        oreport = offset.check_offsets(mesh, args.beam_height, tol=args.tol)
        print(oreport.table())
        ok = ok and oreport.ok
    if not ok:
        print(f"scmc-fab: check failed: {report.summary()}", file=sys.stderr)
        return 1
    return 0


# Sub-commands provided by the fabrication stage; each module has register(subparsers).
_PLUGINS = ("fabrication.export_cli", "fabrication.nesting.cli", "fabrication.cli.inflate")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="scmc-fab",
                     description="Discrete CMC (S-CMC) gridshells: from a CMC surface to an exact "
                                 "circle-packing mesh and its fabrication files.")
    parser.add_argument("--version", action="version", version=f"scmc-fab {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    _add_generate(sub)
    _add_check(sub)
    for name in _PLUGINS:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name and name.startswith(exc.name):
                continue  # that stage is not installed in this build
            raise
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SCMCError as exc:
        print(f"scmc-fab: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("scmc-fab: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
