"""Hostile-user campaign against the command line: counts of broken contracts per category.

    python tools/reliability_campaign.py [--baseline DIR] [--meshes 200] [--exports 12]
                                         [--only meshes|options|fifos|numbers|encodings|interrupts|
                                                 boundaries|drawings|site|rules]
                                         [--examples] [--keep DIR]

Runs every category — mutated meshes (``check``, some through ``export`` and ``nest``), bad
options and paths, FIFOs and devices, huge numbers, text encodings, interrupted runs — each
command in a fresh folder holding a valid mesh, an earlier export and an unrelated folder, and
counts: tracebacks, hangs, multi-line errors, wrong exit codes, leftovers (hidden staging
entries; after a SIGKILL, those the next run did not clean) and inputs or unrelated files
deleted or changed. With ``--baseline DIR`` (another checkout, e.g. ``git archive REV | tar -x
-C DIR``) the same campaign runs there too and the table shows both side by side. ``--only``
runs some categories (the mutants are the same as in a full run); ``--keep DIR`` copies the
input, command line and stderr of every failing case there.
"""

from __future__ import annotations

import argparse
import codecs
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from reliability_support import group_members  # noqa: E402  (the one /proc process probe)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from campaign_films import FILM_CATEGORIES, run_film_categories  # noqa: E402

HANG_S = 60.0
CATEGORIES = ("meshes", "options", "fifos", "numbers", "encodings", "interrupts", *FILM_CATEGORIES)
COUNTS = ("runs", "tracebacks", "hangs", "multi-line", "wrong exit", "leftovers", "deleted")


@dataclass
class Tally:
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(COUNTS, 0))
    examples: dict[str, list[str]] = field(default_factory=dict)

    def bad(self, what: str, argv) -> None:
        self.counts[what] += 1
        self.examples.setdefault(what, []).append(" ".join(map(str, argv))[:160])


class Campaign:
    def __init__(self, checkout: Path, work: Path, keep: Path | None = None) -> None:
        self.checkout = checkout
        self.module = "scmc.cli" if (checkout / "scmc" / "cli").is_dir() else "fabrication.cli"
        self.env = dict(os.environ, PYTHONPATH=str(checkout))
        self.env.pop("PYTHONWARNINGS", None)
        self.work = work
        self.seed = work / "seed"
        self.seed.mkdir()
        self.tallies: dict[str, Tally] = {}
        self.n = 0
        self.keep = keep

    # -- running ---------------------------------------------------------------------------
    def popen(self, argv, cwd):
        return subprocess.Popen([sys.executable, "-m", self.module, *argv], cwd=cwd, env=self.env,
                                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, errors="replace",
                                start_new_session=True)

    def run(self, argv, cwd, timeout=HANG_S):
        proc = self.popen(argv, cwd)
        try:
            out, err = proc.communicate(timeout=timeout)
            return proc.returncode, err, False
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, err = proc.communicate()
            return None, err, True

    def folder(self) -> Path:
        """A fresh folder: m.json (valid), fab/ (an earlier export), unrelated/keep.txt."""
        self.n += 1
        f = self.work / f"run{self.n:05d}"
        shutil.copytree(self.seed, f, symlinks=True)
        return f

    # -- judging ---------------------------------------------------------------------------
    def judge(self, category: str, argv, code, err, hung, folder: Path, before: dict,
              codes=(0, 1, 2)) -> None:
        t = self.tallies.setdefault(category, Tally())
        t.counts["runs"] += 1
        if hung:
            t.bad("hangs", argv)
        if "Traceback" in err:
            t.bad("tracebacks", argv)
        if not hung and code not in codes:
            t.bad("wrong exit", [f"exit {code}:", *argv])
        lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("[")]
        if not hung and code not in (0, None) and code > 0 and len(lines) != 1:
            t.bad("multi-line", [f"{len(lines)} lines:", *argv])
        if not hung and code == 0 and lines and any("Warning" in ln for ln in lines):
            t.bad("multi-line", ["warning on success:", *argv])
        if [p for p in os.listdir(folder) if p.startswith(".")]:
            t.bad("leftovers", argv)
        now = snapshot(folder)
        kept = [k for k in before if k.startswith(("m.json", "in/", "unrelated/"))
                and not ("--force" in argv and k.startswith("unrelated/"))]
        if any(now.get(k) != before[k] for k in kept):
            t.bad("deleted", argv)
        if code not in (0, None) and 0 < code < 128 and now != before:
            t.bad("deleted", ["failed run changed its folder:", *argv])

    def case(self, category: str, argv, prepare=None, codes=(0, 1, 2), timeout=HANG_S) -> None:
        folder = self.folder()
        if prepare:
            argv = prepare(folder, argv) or argv
        before = snapshot(folder)
        code, err, hung = self.run(argv, folder, timeout)
        bad_before = self.bad_count(category)
        self.judge(category, argv, code, err, hung, folder, before, codes)
        if self.keep and self.bad_count(category) > bad_before:
            self.keep_case(folder, argv, code, err)
        shutil.rmtree(folder, ignore_errors=True)

    def bad_count(self, category: str) -> int:
        t = self.tallies.get(category)
        return sum(v for k, v in t.counts.items() if k != "runs") if t else 0

    def keep_case(self, folder: Path, argv, code, err: str) -> None:
        """Copy a failing case's input (in/) and its command, exit code and stderr to --keep."""
        dest = self.keep / folder.name
        dest.mkdir(parents=True, exist_ok=True)
        if (folder / "in").is_dir():
            for p in (folder / "in").iterdir():
                if p.is_file() and not p.is_symlink():
                    shutil.copy2(p, dest / p.name)
        (dest / "case.txt").write_text(f"argv: {' '.join(map(str, argv))}\nexit: {code}\n"
                                       f"stderr:\n{err}")

    # -- categories ------------------------------------------------------------------------
    def make_seed(self) -> dict:
        code, err, hung = self.run(["generate", "unduloid", "--neck", "0.3", "--cells", "6", "6",
                                    "--step", "0.1", "--scale", "10", "-o", "m.json",
                                    "--no-preview", "-q"], self.seed)
        assert code == 0, err
        code, err, hung = self.run(["export", "m.json", "--out", "fab", "-q", "--no-preview",
                                    "--no-glb"], self.seed)
        assert code == 0, err
        (self.seed / "unrelated").mkdir()
        (self.seed / "unrelated" / "keep.txt").write_text("not written by scmc-fab")
        (self.seed / "in").mkdir()
        return json.loads((self.seed / "m.json").read_text())

    def mutated_meshes(self, base: dict, n: int, n_export: int, rng: random.Random) -> None:
        for i in range(n):
            raw = mutate(base, rng)
            command = "check" if i >= 2 * n_export else ("export" if i % 2 else "nest")
            argv = {"check": ["check", "in/x.json"],
                    "export": ["export", "in/x.json", "--out", "fab", "-q", "--no-preview", "--no-glb"],
                    "nest": ["nest", "in/x.json", "--out", "nested", "-q", "--no-preview",
                             "--method", "shelf"]}[command]
            if rng.random() < 0.2 and command == "export":
                argv.append("--force")

            def prepare(folder, argv, raw=raw):
                (folder / "in" / "x.json").write_bytes(raw)
            self.case("mutated meshes", argv, prepare)

    def bad_options(self, rng: random.Random) -> None:
        mesh = ["m.json"]
        cases = [
            ["check", "m.json/"], ["check", ""], ["check", "."], ["check", "missing.json"],
            ["check", "m.json", "--tol", "0"], ["check", "m.json", "--tol", "nan"],
            ["check", "m.json", "--beam-height", "1e308"], ["check", "m.json", "--beam-height", "-1"],
            ["export", *mesh, "--out", "."], ["export", *mesh, "--out", ""], ["export", *mesh, "--out", "./"],
            ["export", *mesh, "--out", ".."], ["export", *mesh, "--out", "m.json"],
            ["export", *mesh, "--out", "unrelated"], ["export", *mesh, "--out", "no/such/dir"],
            ["export", *mesh, "--out", "/proc/x"], ["export", *mesh, "--out", "in", "--force"],
            ["export", "in/../m.json", "--out", "in/..", "--force"],
            ["export", *mesh, "--out", "x", "--beam-height", "1e308"],
            ["export", *mesh, "--out", "x", "--beam-width", "1e308"],
            ["export", *mesh, "--out", "x", "--joint", "1e308"],
            ["export", *mesh, "--out", "x", "--glass-thickness", "1e308"],
            ["export", *mesh, "--out", "x", "--beam-height", "1e-320"],
            ["export", *mesh, "--out", "x", "--beam-height", "nan"],
            ["export", *mesh, "--out", "x", "--step-writer", "nope"],
            ["nest", "fab", "--out", "unrelated"], ["nest", "fab", "--out", "."],
            ["nest", "fab", "--out", ""], ["nest", "fab", "--sheet", "0x0"],
            ["nest", "fab", "--sheet", "1e308x1e308", "--method", "shelf"],
            ["nest", "fab", "--spacing", "-1"], ["nest", "fab", "--trim", "1e308"],
            ["nest", "unrelated"], ["nest", "m.json/"],
            ["generate", "unduloid", "--neck", "0.3", "--cells", "4", "4", "--step", "0.1", "-o", "."],
            ["generate", "unduloid", "--neck", "0.3", "--cells", "4", "4", "--step", "0.1", "-o", ""],
            ["generate", "unduloid", "--neck", "0.3", "--cells", "4", "4", "--step", "0.1", "-o", "fab"],
            ["generate", "unduloid", "--neck", "0.3", "--cells", "4", "4", "--step", "0.1", "-o", "x.json/"],
            ["generate", "unduloid", "--neck", "0.3", "--cells", "4", "4", "--step", "0.1", "-o", "no/x.json"],
            ["generate", "unduloid", "--neck", "0.3", "--cells", "0", "4", "--step", "0.1", "-o", "x.json"],
            ["generate", "unduloid", "--neck", "nan", "--cells", "4", "4", "--step", "0.1", "-o", "x.json"],
            ["generate", "trinoid", "--cells", "8", "15", "--half", "-o", "x.json"],
            ["generate", "noid", "--ends", "1", "-o", "x.json"], ["generate", "noid", "--ends", "0", "-o", "x.json"],
            ["generate", "trinoid", "--end-angle", "30", "--t", "1.001", "-o", "x.json"],
            ["bogus"], [], ["export"], ["check", "--tol"],
        ]
        for argv in cases:
            self.case("bad options and paths", argv)

    def fifos(self) -> None:
        def fifo(name):
            def prepare(folder, argv):
                os.mkfifo(folder / "in" / name)
            return prepare
        for argv, name in [(["check", "in/p.json"], "p.json"),
                           (["export", "in/p.json", "--out", "x", "-q"], "p.json"),
                           (["nest", "in/p.json", "--out", "x", "-q"], "p.json"),
                           (["nest", "in/p.csv", "--out", "x", "-q"], "p.csv"),
                           (["generate", "unduloid", "--neck", "0.3", "--cells", "4", "4", "--step",
                             "0.1", "-o", "in/p.json", "--no-preview", "-q"], "p.json")]:
            self.case("FIFOs and devices", argv, fifo(name), timeout=20)
        for argv in (["check", "/dev/zero"], ["check", "/dev/null"], ["nest", "/dev/zero"],
                     ["export", "/dev/zero", "--out", "x"]):
            self.case("FIFOs and devices", argv, timeout=20)

        def panel_fifo(folder, argv):
            (folder / "in" / "panels").mkdir()
            os.mkfifo(folder / "in" / "panels" / "P0.dxf")
        self.case("FIFOs and devices", ["nest", "in", "--out", "x", "-q"], panel_fifo, timeout=20)

    def huge_numbers(self, base: dict) -> None:
        big = 10 ** 5000 - 1
        edits = {"t": big, "scale": big, "vertices0": big, "faces0": 2 ** 63, "edges0": -2 ** 64,
                 "scale1e160": 1e160, "scale1e308": 1e308, "t1e308": 1e308, "radius1e-320": 1e-320,
                 "zeros": 0}
        for key, value in edits.items():
            data = json.loads(json.dumps(base))
            if key in ("t", "scale"):
                data[key] = value
            elif key.startswith("scale1e"):
                data["scale"] = value
            elif key == "t1e308":
                data["t"] = value
            elif key == "radius1e-320":
                data["sphere_radius"][0] = value
            elif key == "zeros":
                data["vertices"] = [[0, 0, 0]] * len(data["vertices"])
            else:
                arr = data[key[:-1]]
                arr[0][0] = value
            raw = dumps(data)
            for argv in (["check", "in/x.json"],
                         ["export", "in/x.json", "--out", "x", "-q", "--no-preview", "--no-glb", "--force"],
                         ["nest", "in/x.json", "--out", "y", "-q", "--method", "shelf", "--no-preview"]):
                def prepare(folder, argv, raw=raw):
                    (folder / "in" / "x.json").write_bytes(raw)
                self.case("huge numbers", argv, prepare)
        for argv in (["generate", "unduloid", "--neck", "0.3", "--cells", "4", "4", "--step", "0.1",
                      "--t", "1e308", "-o", "x.json", "--no-preview"],
                     ["generate", "trinoid", "--end-angle", "1e-9", "-o", "x.json", "--no-preview"],
                     ["generate", "unduloid", "--neck", "1e-320", "--cells", "4", "4", "--step", "0.1",
                      "-o", "x.json", "--no-preview"],
                     ["generate", "unduloid", "--neck", "0.3", "--cells", "4", "4", "--step", "0.1",
                      "--scale", "1e308", "-o", "x.json", "--no-preview"],
                     ["generate", "unduloid", "--neck", "0.3", "--cells", "9" * 30, "4", "--step",
                      "0.1", "-o", "x.json"],
                     ["generate", "noid", "--ends", "9" * 30, "-o", "x.json"],
                     ["check", "m.json", "--tol", "1e308"], ["check", "m.json", "--tol", "1e-320"]):
            self.case("huge numbers", argv)

    def encodings(self, base: dict) -> None:
        text = json.dumps(base)
        variants = {"bom": codecs.BOM_UTF8 + text.encode(), "utf-16": text.encode("utf-16"),
                    "latin-1": text.replace('"meta": {', '"meta": {"by": "M\u00fcller", ', 1).encode("latin-1"),
                    "nul": text.encode()[:100] + b"\0" + text.encode()[100:],
                    "crlf": text.replace(",", ",\r\n").encode(), "empty": b"", "binary": bytes(range(256))}
        for name, raw in variants.items():
            for argv in (["check", "in/x.json"], ["nest", "in/x.json", "--out", "y", "-q", "--method", "shelf"]):
                def prepare(folder, argv, raw=raw):
                    (folder / "in" / "x.json").write_bytes(raw)
                self.case("encodings", argv, prepare)

    def interrupts(self, n_export_points=(0.5, 2.0, 4.0)) -> None:
        t = self.tallies.setdefault("interrupts", Tally())
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            for command, delays in (("export", n_export_points), ("nest", (2.0,))):
                for delay in delays:
                    folder = self.folder()
                    if command == "export":
                        argv = ["export", "m.json", "--out", "fab"]
                    else:
                        self.run(["nest", "fab", "--out", "nested", "-q", "--method", "shelf"], folder)
                        argv = ["nest", "fab", "--out", "nested", "--time-limit", "20"]
                    before = snapshot(folder)
                    proc = self.popen(argv, folder)
                    time.sleep(delay)
                    finished = proc.poll() is not None
                    if not finished:
                        proc.send_signal(sig)
                    try:
                        _, err = proc.communicate(timeout=HANG_S)
                        code, hung = proc.returncode, False
                    except subprocess.TimeoutExpired:
                        os.killpg(proc.pid, signal.SIGKILL)
                        _, err = proc.communicate()
                        code, hung = None, True
                    t.counts["runs"] += 1
                    label = [sig.name, f"{delay}s", *argv]
                    if hung:
                        t.bad("hangs", label)
                    if "Traceback" in err:
                        t.bad("tracebacks", label)
                    expect = {0, -9} if sig == signal.SIGKILL else {0, 130, 128 + sig}
                    if not hung and code not in expect:
                        t.bad("wrong exit", [f"exit {code}:", *label])
                    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("[")]
                    if code in (130, 143) and lines != ["scmc-fab: interrupted"]:
                        t.bad("multi-line", label)
                    alive = group_alive(proc.pid)
                    deadline = time.monotonic() + 5
                    while alive and time.monotonic() < deadline:
                        time.sleep(0.1)
                        alive = group_alive(proc.pid)
                    if alive:
                        t.bad("leftovers", ["workers alive:", *label])
                        os.killpg(proc.pid, signal.SIGKILL)
                    if snapshot(folder) != before and code != 0:
                        now = snapshot(folder)
                        changed = [k for k in before if now.get(k) != before[k]]
                        if changed:
                            t.bad("deleted", label)
                    # the next run beside it cleans what a killed one left
                    self.run(["export", "m.json", "--out", "fab2", "-q", "--no-preview", "--no-glb"], folder)
                    if [p for p in os.listdir(folder) if p.startswith(".")]:
                        t.bad("leftovers", ["after next run:", *label])
                    shutil.rmtree(folder, ignore_errors=True)

    def all(self, meshes: int, exports: int, only: set[str] | None = None) -> dict[str, Tally]:
        """Every category (or those named in ``only``); the mutants depend only on the seed,
        so ``--only meshes`` gives the same files as the full run."""
        rng = random.Random(14)
        base = self.make_seed()
        steps = {"meshes": lambda: self.mutated_meshes(base, meshes, exports, rng),
                 "options": lambda: self.bad_options(rng), "fifos": self.fifos,
                 "numbers": lambda: self.huge_numbers(base),
                 "encodings": lambda: self.encodings(base), "interrupts": self.interrupts}
        for name, step in steps.items():
            if only is None or name in only:
                step()
        run_film_categories(self, base, only)
        return self.tallies


def group_alive(pgid: int) -> bool:
    return bool(group_members(pgid))


def snapshot(folder: Path) -> dict:
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        if p.is_symlink():
            out[rel] = "->" + os.readlink(p)
        elif p.is_file():
            out[rel] = p.stat().st_size, p.stat().st_mtime_ns
        elif p.is_dir():
            out[rel + "/"] = ""
    return out


def dumps(data) -> bytes:
    limit = sys.get_int_max_str_digits()
    sys.set_int_max_str_digits(0)
    try:
        return json.dumps(data, allow_nan=True).encode()
    finally:
        sys.set_int_max_str_digits(limit)


NASTY = [0, -1, 2, 1e-320, 1e308, -1e308, 2 ** 63, 2 ** 64, float("nan"), float("inf"), None, True,
         "x", [], {}, [1, 2], 0.5, 1e160]


def mutate(base: dict, rng: random.Random) -> bytes:
    """One to three random edits of the mesh (fields, elements, rows, lengths, scalings)."""
    data = json.loads(json.dumps(base))
    arrays = ["vertices", "faces", "edges", "gauss", "sphere_radius", "curvature_sign"]
    for _ in range(rng.randint(1, 3)):
        kind = rng.choice(["set", "delete", "element", "row", "length", "scale", "swap"])
        name = rng.choice(arrays + ["t", "scale", "units", "format", "version", "meta"]) \
            if kind in ("set", "delete") else rng.choice(arrays)
        rows = data.get(name)
        if kind == "set":
            data[name] = rng.choice(NASTY)
        elif kind == "delete":
            data.pop(name, None)
        elif not isinstance(rows, list) or not rows:
            continue
        elif kind == "element":
            i = rng.randrange(len(rows))
            if isinstance(rows[i], list) and rows[i]:
                rows[i][rng.randrange(len(rows[i]))] = rng.choice(NASTY)
            else:
                rows[i] = rng.choice(NASTY)
        elif kind == "row":
            rows[rng.randrange(len(rows))] = rng.choice(NASTY)
        elif kind == "length":
            i = rng.randrange(len(rows))
            if rng.random() < 0.5:
                del rows[i:]
            else:
                rows.insert(i, rows[i])
        elif kind == "swap":
            i, j = rng.randrange(len(rows)), rng.randrange(len(rows))
            rows[i], rows[j] = rows[j], rows[i]
        elif kind == "scale":
            f = rng.choice([0.0, -1.0, 2.0, 1e-320, 1e160, 1e308, 1.0 + 1e-6])
            data[name] = [[x * f if isinstance(x, (int, float)) else x for x in r] if isinstance(r, list)
                          else r * f if isinstance(r, (int, float)) else r for r in rows]
    return dumps(data)


def table(results: dict[str, dict[str, Tally]]) -> str:
    names = list(results)
    cats = list(next(iter(results.values())))
    head = "| category | " + " | ".join(f"{c} ({n})" if len(names) > 1 else c
                                        for c in COUNTS for n in names) + " |"
    lines = [head, "|" + "---|" * (1 + len(COUNTS) * len(names))]
    for cat in cats:
        cells = [str(results[n][cat].counts[c]) for c in COUNTS for n in names]
        lines.append(f"| {cat} | " + " | ".join(cells) + " |")
    tot = [str(sum(results[n][cat].counts[c] for cat in cats)) for c in COUNTS for n in names]
    lines.append("| total | " + " | ".join(tot) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", type=Path, help="another checkout to run side by side")
    ap.add_argument("--meshes", type=int, default=200, help="mutated meshes (default 200)")
    ap.add_argument("--exports", type=int, default=12,
                    help="of those, how many go through export and nest each (default 12)")
    ap.add_argument("--examples", action="store_true", help="print the failing command lines")
    ap.add_argument("--keep", type=Path, help="copy each failing case's input and stderr here")
    ap.add_argument("--only", action="append", choices=CATEGORIES,
                    help="run only this category (repeatable)")
    args = ap.parse_args()
    results = {}
    checkouts = {"this": ROOT, **({"baseline": args.baseline.resolve()} if args.baseline else {})}
    for name, checkout in checkouts.items():
        with tempfile.TemporaryDirectory(prefix="campaign-") as work:
            start = time.perf_counter()
            results[name] = Campaign(checkout, Path(work), args.keep).all(
                args.meshes, args.exports, set(args.only) if args.only else None)
            print(f"{name}: {checkout} in {time.perf_counter() - start:.0f} s", file=sys.stderr)
    print(table(results))
    if args.examples:
        for name, tallies in results.items():
            for cat, t in tallies.items():
                for what, cases in t.examples.items():
                    for c in cases[:8]:
                        print(f"{name} | {cat} | {what} | {c}")


if __name__ == "__main__":
    main()
