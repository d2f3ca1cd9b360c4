"""Solving ahead: a replay finds the next solve from the results known, guesses never change
the layout, and the solves run in a clean process (a script that solved before still nests)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fabrication.nesting import NestingOptions, Sheet, layout_problems, make_part, nest_panels
from fabrication.nesting import search
from fabrication.nesting.search import ahead
from fabrication.nesting.search.zygote import Zygote
from scmc.errors import SCMCError

ROOT = Path(__file__).resolve().parents[1]
SHEET = Sheet(1240.0, 1240.0, 20.0)
OPTIONS = NestingOptions(spacing=10.0, evaluations=300)


def squares(n: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    return [make_part(f"q{i:02d}", [(0, 0), (s, 0), (s, s), (0, s)])
            for i, s in enumerate(rng.uniform(200, 500, n))]


def rows(result) -> list:
    return [(p.part, p.sheet, p.x, p.y, p.rotation) for s in result.sheets for p in s.placements]


def recorded_job(parts):
    """The solves of a one-worker run in order (key, result), and a replay of the same job."""
    import time
    from dataclasses import replace
    from concurrent.futures import ThreadPoolExecutor

    frame = search.Frame.of(SHEET, OPTIONS)
    frame.boxes = None
    order = search.pool_order(parts, OPTIONS.seed)
    budget = search.plan_budget(order, SHEET, OPTIONS, time.perf_counter())
    log = []

    def recording(subset, *args, **kwargs):
        run = search.solve_strip(subset, *args, **kwargs)
        seed, quarter, boost = args[3], args[4], args[5]
        log.append((ahead.key_of(subset, seed, quarter, boost), run))
        return run

    with ThreadPoolExecutor(1) as executor:
        base = search.Search(frame, OPTIONS, budget, executor)
        search.fill_sheets(order, replace(base, solve=recording))

    def replay(solve):
        search.fill_sheets(order, replace(base, executor=ahead.InlineExecutor(),
                                          tally=search.Tally(), solve=solve))
    return log, replay


def test_replay_asks_for_the_first_solve_not_known():
    """With the first k results known the replay asks for solve k + 1 exactly (parts in
    order, seed, strategy, budget); with all known it ends without asking."""
    log, replay = recorded_job(squares(30, 2))
    assert len(log) >= 6
    for k in (0, 1, len(log) // 2, len(log) - 1):
        request = ahead.next_request(replay, dict(log[:k]))
        assert request is not None and ahead.key_of(*request) == log[k][0]
    assert ahead.next_request(replay, dict(log)) is None


@pytest.mark.parametrize("guess", ["fits", "overflows", "adaptive"])
def test_guesses_never_change_the_layout(monkeypatch, guess):
    """Whatever a replay assumes of the running solves (every set fits, none does, or the
    default guess), the layout is the one solved one at a time without solving ahead."""
    parts = squares(60, 5)
    plain = nest_panels(parts, SHEET, OPTIONS, workers=1)
    pools = []
    made = ahead.AheadPool.__init__

    def spy(self, *args, **kwargs):
        made(self, *args, **kwargs)
        pools.append(self)
    monkeypatch.setattr(ahead.AheadPool, "__init__", spy)
    if guess != "adaptive":
        def forced(self, key):
            fit = search.Trial([(i, 0.0, False, np.zeros(2)) for i in range(len(key[0]))],
                               self.shares[key] * self.usable, True)
            return search.StripRun(fit, self.limit, False) if guess == "fits" else ahead.OVERFLOW
        monkeypatch.setattr(ahead.AheadPool, "guess", forced)
    fast = nest_panels(parts, SHEET, OPTIONS)
    assert rows(fast) == rows(plain)
    assert (fast.solves, fast.evaluations) == (plain.solves, plain.evaluations)
    assert layout_problems(fast) == []
    assert pools and pools[0].ahead > 0  # solves were started ahead
    assert pools[0].zygote.proc.poll() is not None  # and the zygote has ended


def test_a_script_that_solved_before_still_nests(tmp_path):
    """sparrow's thread pool, once a process has solved, does not survive a fork: the solves
    come from a clean process, so a script that called sparrow itself first still nests."""
    script = tmp_path / "solve_then_nest.py"
    script.write_text(textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        import numpy as np
        from fabrication.nesting import NestingOptions, Sheet, make_part, nest_panels
        from fabrication.nesting.search import Budget, Frame, solve_strip
        rng = np.random.default_rng(1)
        parts = [make_part(f"q{{i}}", [(0, 0), (s, 0), (s, s), (0, s)])
                 for i, s in enumerate(rng.uniform(200, 500, 30))]
        sheet, options = Sheet(1240.0, 1240.0, 20.0), NestingOptions(spacing=10.0,
                                                                     evaluations=300)
        solve_strip(parts[:12], Frame.of(sheet, options), options, Budget(300, 1e12), 0)
        print(nest_panels(parts, sheet, options).n_sheets)
    """))
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=180)
    assert run.returncode == 0, run.stderr
    assert int(run.stdout.split()[-1]) >= 1


def test_a_dead_zygote_is_one_line():
    """The solver process killed from outside: the job fails with one SCMCError line."""
    parts = squares(12, 3)
    frame = search.Frame.of(SHEET, OPTIONS)
    import time

    budget = search.Budget(300, time.perf_counter() + 600)
    zygote = Zygote()
    try:
        zygote.job((frame, OPTIONS, budget, None))
        os.kill(zygote.proc.pid, signal.SIGKILL)
        zygote.proc.wait()
        with pytest.raises(SCMCError, match="solver process ended") as err:
            zygote.solve(0, (parts, 0, False, 1.0))
            zygote.result()
        assert "\n" not in str(err.value)
    finally:
        zygote.close()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_interrupted_nest_leaves_no_solver_behind(tmp_path, sig):
    """A signal while the zygote and its solves run: one line and the usual exit code for
    SIGINT/SIGTERM, and within seconds no process of the job is left (the solves end with
    the zygote, the zygote at the end of its input), even after a SIGKILL of the command."""
    from reliability_support import CLI, cli_env, error_lines, group_members, kill_group, \
        wait_until

    csv = tmp_path / "panels.csv"
    lines = ["panel,x_mm,y_mm"]
    for part in squares(60, 9):
        lines += [f"{part.name},{x:.3f},{y:.3f}" for x, y in part.outline]
    csv.write_text("\n".join(lines) + "\n")
    proc = subprocess.Popen([*CLI, "nest", str(csv), "--sheet", "1240x1240", "--evaluations",
                             "20000", "--out", str(tmp_path / "out"), "--no-preview"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=cli_env(), start_new_session=True)
    try:
        # the zygote and at least one solve of it are running
        assert wait_until(lambda: len(group_members(proc.pid)) >= 3, 60), "no solves started"
        proc.send_signal(sig)
        code = proc.wait(30)
        stderr = proc.stderr.read()
        assert wait_until(lambda: not group_members(proc.pid), 5), group_members(proc.pid)
    finally:
        kill_group(proc.pid)
    if sig == signal.SIGKILL:
        assert code == -signal.SIGKILL
    else:
        assert code == 128 + sig, stderr
        assert error_lines(stderr) == ["scmc-fab: interrupted"], stderr
    assert not (tmp_path / "out").exists()
