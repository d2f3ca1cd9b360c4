"""``scmc-fab nest``: panel outlines onto stock glass sheets (a thin layer over the library)."""

from __future__ import annotations

import argparse
from functools import partial
from pathlib import Path

from fabrication.nesting.limits import DEFAULT_TIME_LIMIT

from scmc.cli.args import number, output_folder_name, sheet_size, whole


ORDER = 40   # its place in scmc-fab --help


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``nest`` sub-command."""
    nest = subparsers.add_parser(
        "nest", help="nest glass panel outlines onto stock sheets",
        description="Place every panel outline (an export folder with panels/P*.dxf, a folder "
                    "of P*.dxf, a panel,x_mm,y_mm CSV, or an scmc-mesh JSON) on as few stock "
                    "sheets as possible; write sheets/S<nn>.dxf, nesting.csv and nesting.png.")
    nest.add_argument("source", metavar="DIR_OR_MESH", help="export folder, mesh .json or .csv")
    nest.add_argument("--sheet", type=sheet_size, default=(6000.0, 3210.0), metavar="LxH",
                      help="stock sheet size in mm (default 6000x3210)")
    nest.add_argument("--spacing", type=number, default=10.0, metavar="MM",
                      help="minimum gap between panels in mm (default 10)")
    nest.add_argument("--trim", type=number, default=20.0, metavar="MM",
                      help="unusable border along every sheet edge in mm (default 20)")
    nest.add_argument("--rotations", choices=("free", "90", "none"), default="free",
                      help="panel rotations allowed: any angle, quarter turns, or none "
                           "(default free)")
    mirror = nest.add_mutually_exclusive_group()
    mirror.add_argument("--allow-mirror", dest="allow_mirror", action="store_true",
                        help="let panels be flipped (only for glass without a coated side)")
    mirror.add_argument("--no-mirror", dest="allow_mirror", action="store_false",
                        help="never flip panels (the default: coated glass has a side)")
    nest.add_argument("--time-limit", type=number, default=DEFAULT_TIME_LIMIT, metavar="S",
                      help="safety cap on the nesting time in seconds (default "
                           f"{DEFAULT_TIME_LIMIT:g}); a run that reaches it says which solves "
                           "it cut and is marked non-reproducible in nesting.csv")
    nest.add_argument("--seed", type=whole, default=0, help="solver seed (default 0)")
    nest.add_argument("--evaluations", type=whole, default=None, metavar="N",
                      help="solver evaluations per panel and solve (default: sized from the "
                           "job alone, so that every machine gives the same layout)")
    nest.add_argument("--joint", type=number, default=None, metavar="W",
                      help="joint width in mesh units when the source is a mesh (default "
                           "0.02 m, converted to the mesh's units)")
    nest.add_argument("--method", choices=("sparrow", "shelf"), default="sparrow",
                      help="sparrow nesting (default) or the bounding-rectangle shelf baseline")
    nest.add_argument("--out", metavar="DIR", default=None, type=output_folder_name,
                      help="output folder (default: DIR/nesting, or MESH_nesting next to a file); "
                           "an existing one is replaced only if scmc-fab wrote it (or with "
                           "--force), never if it holds the source")
    nest.add_argument("--force", action="store_true",
                      help="replace an existing --out folder that scmc-fab did not write")
    nest.add_argument("--no-preview", action="store_true", help="do not write nesting.png")
    nest.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    nest.set_defaults(func=run, allow_mirror=False)


def default_out(source: str) -> Path:
    """``DIR/nesting`` for a folder, ``<stem>_nesting`` beside a file."""
    path = Path(source)
    return path / "nesting" if path.is_dir() else path.with_name(f"{path.stem}_nesting")


def run(args: argparse.Namespace) -> int:
    """Read, nest, check, write; print the one-line summary."""
    from scmc.errors import CheckFailed
    from scmc.progress import Progress
    from scmc.staging import output_folder

    from fabrication.nesting import (NestingOptions, Sheet, layout_problems, nest_panels, read_parts,
                                     shelf_nest, write_nesting)
    from fabrication.nesting.inputs import input_paths

    progress = Progress(4, enabled=not args.quiet)
    sheet = Sheet(args.sheet[0], args.sheet[1], args.trim)
    options = NestingOptions(spacing=args.spacing, rotations=args.rotations,
                             allow_mirror=args.allow_mirror, time_limit=args.time_limit,
                             seed=args.seed, evaluations=args.evaluations)
    sheet.check()
    options.check(sheet)
    out = Path(args.out) if args.out else default_out(args.source)
    inputs = input_paths(args.source)     # the source and the panel folder it reads
    output_folder(out, args.force, inputs)   # refused before the work, not after
    with progress.stage("reading panel outlines"):
        parts = read_parts(args.source, joint=args.joint)
    nest = partial(nest_panels, progress=progress) if args.method == "sparrow" else shelf_nest
    with progress.stage(f"nesting {len(parts)} panels ({args.method})"):
        result = nest(parts, sheet, options)
    with progress.stage("checking the layout"):
        problems = layout_problems(result)
    if problems:
        raise CheckFailed(f"layout check failed: {problems[0]} ({len(problems)} problem(s))")
    with progress.stage(f"writing {out}"):
        write_nesting(result, out, preview=not args.no_preview, force=args.force,
                      inputs=inputs)
    for note in result.diagnostics:
        print(f"note: {note}")
    print(result.summary())
    return 0
