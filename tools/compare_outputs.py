#!/usr/bin/env python3
"""Byte-for-byte comparison of every output of the command line against a git revision.

Builds the same set of outputs twice, once with the code of ``--ref`` (checked out with
``git worktree add`` into a temporary folder and imported from there through PYTHONPATH) and
once with the working tree, then compares them file by file:

- scmc-mesh JSON: identical text once ``meta.timings_s`` (wall-clock times) is blanked;
- the commands' transcripts (help texts, check tables, nesting summaries, error lines, exit
  codes): identical once the nesting summary's wall-clock time is blanked;
- STEP, DXF, CSV, glTF, offset-check JSON and PNG: identical bytes. A PNG that differs
  is also compared pixel by pixel, to tell a changed figure from a changed encoding.

Usage (from the repository root)::

    python tools/compare_outputs.py [--ref 43ff2fe] [--keep DIR]
    python tools/compare_outputs.py --folders A B [--shift DX DY DZ]

The second form compares two export folders of one model placed in two places, the same files
apart from coordinates (``tools/compare_folders.py``).

Exits 0 when everything is identical, 1 otherwise. The cases are small (a few minutes on two
cores); the sparrow nesting runs with a fixed number of evaluations and a time limit far above
what it needs, so its layout does not depend on the machine's load.
"""

from __future__ import annotations

import argparse
import filecmp
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# (name, arguments after the command-line module); files are written below the case folder.
# "{out}" is replaced by the case folder.
CASES: list[tuple[str, list[str]]] = [
    ("help", ["--help"]),
    ("help-generate", ["generate", "--help"]),
    ("help-unduloid", ["generate", "unduloid", "--help"]),
    ("help-trinoid", ["generate", "trinoid", "--help"]),
    ("help-noid", ["generate", "noid", "--help"]),
    ("help-check", ["check", "--help"]),
    ("help-export", ["export", "--help"]),
    ("help-nest", ["nest", "--help"]),
    ("demo-generate", ["generate", "trinoid", "--half", "--scale", "8", "-o", "{out}/trinoid.json", "-q"]),
    ("demo-check", ["check", "{out}/trinoid.json", "--beam-height", "0.12"]),
    ("demo-export", ["export", "{out}/trinoid.json", "--out", "{out}/fab", "-q"]),
    ("unduloid-16", ["generate", "unduloid", "--neck", "0.3", "--cells", "16", "16", "--step", "0.08",
                     "-o", "{out}/u16.json", "-q"]),
    ("unduloid-16-check", ["check", "{out}/u16.json"]),
    ("unduloid-minus", ["generate", "unduloid", "--neck", "0.3", "--cells", "16", "16", "--step",
                        "0.08", "--sheet", "minus", "-o", "{out}/u16-minus.json", "-q"]),
    ("unduloid-minus-check", ["check", "{out}/u16-minus.json"]),
    ("unduloid-12x8", ["generate", "unduloid", "--neck", "0.3", "--cells", "12", "8", "--step", "0.1",
                       "--scale", "10", "-o", "{out}/u12.json", "-q"]),
    ("unduloid-12x8-export", ["export", "{out}/u12.json", "--out", "{out}/u12-fab", "-q"]),
    ("noid-4", ["generate", "noid", "--ends", "4", "--t", "1.0005", "-o", "{out}/quad.json", "-q"]),
    ("nest-shelf", ["nest", "{out}/u12-fab", "--method", "shelf", "--out", "{out}/nest-shelf", "-q"]),
    ("nest-sparrow", ["nest", "{out}/u12-fab", "--evaluations", "40", "--time-limit", "3600",
                      "--out", "{out}/nest-sparrow", "-q"]),
    # the film chain: a drawn window inflated, the whole-film net on it, checked and exported
    ("film-inflate", ["inflate", "{root}/examples/boundaries/window.json", "--volume", "1",
                      "--edge-length", "0.1", "-o", "{out}/window.ply", "-q"]),
    ("film-mesh", ["generate", "mesh", "{out}/window.ply", "--edge-length", "0.1",
                   "-o", "{out}/window-net.json", "-q"]),
    ("film-check", ["check", "{out}/window-net.json"]),
    ("film-export", ["export", "{out}/window-net.json", "--beam-height", "0.02", "--beam-width",
                     "0.01", "--out", "{out}/window-fab", "-q"]),
    ("film-nest", ["nest", "{out}/window-fab", "--method", "shelf", "--out", "{out}/window-nest", "-q"]),
    # errors: one line on stderr, exit code
    ("error-cells", ["generate", "unduloid", "--neck", "0.3", "--cells", "0", "4", "--step", "0.1",
                     "-o", "{out}/bad.json"]),
    ("error-missing", ["check", "{out}/missing.json"]),
    ("error-neck", ["generate", "unduloid", "--neck", "0.7", "--cells", "4", "4", "--step", "0.1",
                    "-o", "{out}/bad.json", "-q"]),
    ("error-nest-sheet", ["nest", "{out}/u12-fab", "--sheet", "10x10", "--out", "{out}/nest-bad", "-q"]),
    # failed solves: the ODCP's reason inside the generator's line
    ("error-trinoid-cells", ["generate", "trinoid", "--cells", "12", "16", "-o", "{out}/bad.json", "-q"]),
    ("error-trinoid-t", ["generate", "trinoid", "--t", "1.01", "-o", "{out}/bad.json", "-q"]),
]
# Fields of ``meta`` that measure wall-clock time.
TIMING_KEYS = ("timings_s",)
# The nesting summary ends with its wall-clock time ("…; sparrow, 2.6 s").
NEST_TIME = re.compile(r"^(\d+ panels on .*), [0-9.]+ s$", re.M)


def cli_module(tree: Path) -> str:
    """The command-line module of a checkout: ``scmc.cli`` where it exists (else the older
    ``fabrication.cli``)."""
    return "scmc.cli" if (tree / "scmc" / "cli" / "__init__.py").is_file() else "fabrication.cli"


def run_cases(tree: Path, out: Path, python: str) -> None:
    """Run every case with the code of ``tree``; write outputs and a transcript into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, PYTHONPATH=str(tree), PYTHONHASHSEED="0", MPLBACKEND="Agg")
    module = cli_module(tree)
    for name, args in CASES:
        argv = [a.replace("{out}", str(out)).replace("{root}", str(ROOT)) for a in args]
        proc = subprocess.run([python, "-m", module, *argv], cwd=out, env=env,
                              capture_output=True, text=True)
        # paths in messages name the case folder: make them comparable
        text = (f"exit {proc.returncode}\n--- stdout\n{proc.stdout}--- stderr\n"
                f"{proc.stderr if name.startswith('error') or proc.returncode else ''}")
        (out / f"{name}.log").write_text(text.replace(str(out), "<out>"), encoding="utf-8")
        print(f"  {name}: exit {proc.returncode}", flush=True)


def _mesh_text(path: Path) -> str:
    data = json.loads(path.read_text(encoding="utf-8"))
    for record in (data.get("meta", {}), data):   # an scmc-mesh's meta; a film's figures
        for key in TIMING_KEYS:
            if key in record:
                record[key] = "<timings>"
    return json.dumps(data, allow_nan=True)


def _log_text(path: Path) -> str:
    return NEST_TIME.sub(r"\1, <time> s", path.read_text(encoding="utf-8"))


def _is_mesh(path: Path) -> bool:
    return path.suffix == ".json" and path.name != "offset-check.json"


def _png_pixels_equal(a: Path, b: Path) -> bool:
    import matplotlib.image as mpimg
    import numpy as np

    pa, pb = mpimg.imread(a), mpimg.imread(b)
    return pa.shape == pb.shape and bool(np.array_equal(pa, pb))


def compare(ref: Path, new: Path) -> list[str]:
    """Differences between the two output trees, one line each (empty: identical)."""
    problems = []
    files_ref = {p.relative_to(ref) for p in ref.rglob("*") if p.is_file()}
    files_new = {p.relative_to(new) for p in new.rglob("*") if p.is_file()}
    for rel in sorted(files_ref - files_new):
        problems.append(f"missing in the working tree: {rel}")
    for rel in sorted(files_new - files_ref):
        problems.append(f"only in the working tree: {rel}")
    counts: dict[str, int] = {}
    for rel in sorted(files_ref & files_new):
        a, b = ref / rel, new / rel
        kind = rel.suffix or rel.name
        counts[kind] = counts.get(kind, 0) + 1
        if _is_mesh(a):
            same = _mesh_text(a) == _mesh_text(b)
        elif rel.suffix == ".log":
            same = _log_text(a) == _log_text(b)
        else:
            same = filecmp.cmp(a, b, shallow=False)
        if not same:
            note = ""
            if rel.suffix == ".png":
                note = " (pixels identical: encoding only)" if _png_pixels_equal(a, b) else " (pixels differ)"
            problems.append(f"differs: {rel}{note}")
    summary = ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))
    print(f"compared {sum(counts.values())} files: {summary}")
    return problems


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--folders":
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from compare_folders import main as compare_folders_main

        return compare_folders_main(argv[1:])
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ref", default="43ff2fe", help="reference git revision (default 43ff2fe)")
    parser.add_argument("--python", default=sys.executable, help="interpreter with the dependencies")
    parser.add_argument("--keep", metavar="DIR", default=None,
                        help="keep both output trees in DIR (ref/, new/); a DIR/ref built for the "
                             "same revision and cases is reused")
    args = parser.parse_args(argv)
    rev = subprocess.run(["git", "rev-parse", "--verify", args.ref + "^{commit}"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout.strip()
    base = Path(args.keep).resolve() if args.keep else Path(tempfile.mkdtemp(prefix="scmc-compare-"))
    base.mkdir(parents=True, exist_ok=True)
    ref_out, new_out = base / "ref", base / "new"
    stamp, key = base / "ref.revision", f"{rev} {hashlib.sha256(repr(CASES).encode()).hexdigest()[:16]}"
    try:
        if not (ref_out.is_dir() and stamp.is_file() and stamp.read_text().strip() == key):
            shutil.rmtree(ref_out, ignore_errors=True)
            checkout = Path(tempfile.mkdtemp(prefix="scmc-ref-")) / "tree"
            subprocess.run(["git", "worktree", "add", "--detach", str(checkout), rev], cwd=ROOT,
                           check=True, capture_output=True)
            try:
                print(f"reference {rev[:10]} ({cli_module(checkout)}):", flush=True)
                run_cases(checkout, ref_out, args.python)
            finally:
                subprocess.run(["git", "worktree", "remove", "--force", str(checkout)], cwd=ROOT,
                               check=False, capture_output=True)
                shutil.rmtree(checkout.parent, ignore_errors=True)
            stamp.write_text(key + "\n")
        else:
            print(f"reference {rev[:10]}: reusing {ref_out}")
        shutil.rmtree(new_out, ignore_errors=True)
        print(f"working tree ({cli_module(ROOT)}):", flush=True)
        run_cases(ROOT, new_out, args.python)
        problems = compare(ref_out, new_out)
    finally:
        if not args.keep:
            shutil.rmtree(base, ignore_errors=True)
    for line in problems:
        print(line)
    print("identical" if not problems else f"{len(problems)} difference(s)")
    return 0 if not problems else 1


if __name__ == "__main__":
    sys.exit(main())
