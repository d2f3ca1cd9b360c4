"""``scmc-fab sweep``: the variants of a SPEC.toml on a Dask cluster (:mod:`fabrication.sweep`)."""

from __future__ import annotations

import argparse

from scmc.cli.args import output_folder_name, positive_int


ORDER = 70   # its place in scmc-fab --help


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` sub-command."""
    p = subparsers.add_parser(
        "sweep", help="run the variants of a design sweep on a Dask cluster",
        description="Run every variant of SPEC.toml (a base case, axes over its options, the "
                    "stages to run and the metrics to keep; see docs/sweep.md) on a local Dask "
                    "cluster or an existing scheduler. Each finished variant is written at once "
                    "to OUT/variants/<key> (named by its options and the tool's version); "
                    "OUT/results.parquet, results.csv, plots/*.png and summary.html gather them.")
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep's specification")
    p.add_argument("-o", "--output", required=True, metavar="OUT", type=output_folder_name,
                   help="sweep folder (created; reused by --resume)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:8786",
                       help="address of a running Dask scheduler (its workers must see OUT)")
    where.add_argument("--workers", type=positive_int, metavar="N",
                       help="processes of the local cluster (default: one per core)")
    where.add_argument("--serial", action="store_true",
                       help="run the variants one after the other in this process, without Dask")
    p.add_argument("--resume", action="store_true",
                   help="keep the variants already finished in OUT and run only the others")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read the SPEC, run the sweep, print the summary line; 1 when a variant was lost (its
    task never finished: ``--resume`` runs it again), 0 when every variant has its row, a
    failed variant's one-line error included."""
    from fabrication.sweep import read_spec, run_sweep
    from fabrication.sweep.driver import stderr_report

    spec = read_spec(args.spec)
    outcome = run_sweep(spec, args.output, scheduler=args.scheduler, workers=args.workers,
                        resume=args.resume, serial=args.serial, report=stderr_report(args.quiet))
    print(f"sweep {outcome.out}: {len(outcome.rows)} variants, {outcome.failed} not ok, "
          f"{outcome.ran} run in {outcome.wall_s:.1f} s on {outcome.workers} worker(s), "
          f"{outcome.reused} kept from before")
    return 1 if outcome.lost else 0
