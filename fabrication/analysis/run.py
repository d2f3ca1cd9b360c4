"""Load cases, their combinations, and the results of each: displacements, member forces,
utilisation, reactions and linear buckling.

Combinations after EN 1990 (Eq. 6.10, STR, persistent situations): ULS 1.35 G + 1.5 S for each
variable case S (and 1.35 G alone); SLS, characteristic (Eq. 6.14b): G + S. The member check is
the linear interaction of EN 1993-1-1 6.2.1(7), elastic section, γ_M0 = 1.0:

    U = |N|/(A f_y) + |M_y|/(W_y f_y) + |M_z|/(W_z f_y)   at either end of every member,

with no shear, no lateral-torsional and no member buckling check: the global stability is
the linear buckling analysis (LBA) of each combination, λ_1 its first load factor.
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from dataclasses import dataclass, field

import numpy as np

from scmc.errors import SCMCError

from .model import DOF, FrameModel
from .reference import end_forces

GAMMA_G, GAMMA_Q = 1.35, 1.5


class AnalysisFailed(SCMCError):
    """A solver gave no answer for a valid model (exit code 1, as a failed check)."""

    exit_code = 1
CASES = ("self", "snow", "snow-half")
SNOW_RANGE = (1e-6, 1e3)   # kN/m²: beyond it the value is a typing error, not a roof load


@dataclass(frozen=True)
class Load:
    """A load case: nodal loads (6N,) and, for loads along the members, their fixed-end
    forces (M, 12) in element axes."""

    nodal: np.ndarray
    member: np.ndarray | float = 0.0


@dataclass(frozen=True)
class Combination:
    """A named linear combination of load cases; ``kind`` is ``ULS`` or ``SLS``."""

    name: str
    kind: str
    factors: dict[str, float]


@dataclass
class Result:
    """The response to one load case or combination."""

    name: str
    kind: str                      # "case", "ULS" or "SLS"
    factors: dict[str, float]
    u: np.ndarray                  # (6N,) nodal displacements (m, rad)
    load: np.ndarray               # (6N,) nodal loads (N, N·m)
    reactions: np.ndarray          # (N, 6) support reactions (N, N·m)
    forces: np.ndarray             # (M, 12) element end forces in element axes
    utilisation: np.ndarray        # (M,)
    buckling: np.ndarray = field(default_factory=lambda: np.zeros(0))   # λ_i > 0, increasing
    mode: np.ndarray | None = None  # (6N,) first buckling mode

    @property
    def deflection(self) -> np.ndarray:
        """Translation magnitude of every node (m)."""
        return np.linalg.norm(self.u.reshape(-1, DOF)[:, :3], axis=1)

    def equilibrium(self) -> float:
        """|Σ reactions + Σ loads| / |Σ loads| over the three force components."""
        applied = self.load.reshape(-1, DOF)[:, :3].sum(axis=0)
        total = self.reactions[:, :3].sum(axis=0) + applied
        return float(np.linalg.norm(total) / np.linalg.norm(applied))


def parse_loads(text: str) -> dict[str, float]:
    """``self,snow:0.8,snow-half:0.8`` → {case: value}; snow values in kN/m² of plan."""
    out: dict[str, float] = {}
    for item in (t.strip() for t in text.split(",")):
        name, _, value = item.partition(":")
        if name not in CASES:
            raise SCMCError(f"unknown load case {name!r} in --loads: expected "
                            f"{', '.join(CASES)} (snow cases as snow:KN_PER_M2)")
        if name == "self":
            if value:
                raise SCMCError("the self-weight case takes no value: write 'self'")
            out[name] = 1.0
            continue
        try:
            s = float(value)
        except ValueError:
            raise SCMCError(f"load case {name} needs a value in kN/m² (e.g. {name}:0.8), "
                            f"got {value!r}") from None
        if not (np.isfinite(s) and s > 0):
            raise SCMCError(f"load case {name}: {value} kN/m² puts no load on the gridshell")
        if not SNOW_RANGE[0] <= s <= SNOW_RANGE[1]:
            raise SCMCError(f"load case {name}: {value} kN/m² is not a snow load (expected "
                            f"{SNOW_RANGE[0]:g} to {SNOW_RANGE[1]:g} kN/m²)")
        out[name] = s
    return out


def combinations(cases: list[str]) -> list[Combination]:
    """EN 1990 combinations of the cases present."""
    variable = [c for c in cases if c != "self"]
    g = {"self": 1.0} if "self" in cases else {}
    out = []
    if g:
        out.append(Combination("ULS 1.35 G", "ULS", {"self": GAMMA_G}))
    for s in variable:
        label = ("1.35 G + " if g else "") + f"1.5 {s}"
        out.append(Combination(f"ULS {label}", "ULS", {**{k: GAMMA_G for k in g}, s: GAMMA_Q}))
    for s in variable:
        if g:
            out.append(Combination(f"SLS G + {s}", "SLS", {"self": 1.0, s: 1.0}))
    return out


def utilisation(model: FrameModel, forces: np.ndarray, fy: float) -> np.ndarray:
    """Linear interaction |N|/N_Rd + |M_y|/M_y,Rd + |M_z|/M_z,Rd, worst end (see the module)."""
    s = model.sections
    u = [np.abs(forces[:, 6 * k]) / (s.area * fy) + np.abs(forces[:, 6 * k + 4]) / (s.wy * fy)
         + np.abs(forces[:, 6 * k + 5]) / (s.wz * fy) for k in (0, 1)]
    return np.maximum(u[0], u[1])


def check_loaded(model: FrameModel, solver, name: str, f: np.ndarray) -> None:
    """A case whose whole load falls on restrained directions loads nothing."""
    free = solver.T.T @ f
    if not np.any(np.abs(free) > 1e-12 * max(np.abs(f).max(initial=0.0), 1e-300)):
        where = "is zero" if not np.any(f) else "falls on the supports only"
        raise SCMCError(f"load case {name} loads nothing: its load {where}")


def respond(model: FrameModel, solver, name: str, kind: str, factors: dict[str, float],
            u: np.ndarray, load: Load, fy: float) -> Result:
    """Reactions, forces and utilisation of a solved load."""
    f = load.nodal
    reactions = (solver.K @ u - f).reshape(-1, DOF)
    forces = end_forces(model, u) - load.member
    return Result(name=name, kind=kind, factors=factors, u=u, load=f, reactions=reactions,
                  forces=forces, utilisation=utilisation(model, forces, fy))


def analyse(model: FrameModel, loads: dict[str, Load | np.ndarray], fy: float, solver,
            modes: int = 2, stage=None) -> tuple[list[Result], dict[str, float]]:
    """Every case and combination solved by ``solver``; the first buckling factors of every
    case and ULS combination. ``stage(label)``, a context manager (e.g. a progress stage),
    wraps the statics and the buckling. Returns the results and the times (s) of both."""
    stage = stage or (lambda label: nullcontext())
    times: dict[str, float] = {}
    loads = {n: x if isinstance(x, Load) else Load(x) for n, x in loads.items()}
    with stage(f"statics, {len(loads)} load case{'s' * (len(loads) > 1)}"):
        t0 = time.perf_counter()
        for name, x in loads.items():
            check_loaded(model, solver, name, x.nodal)
        base = {name: solver.solve(x.nodal) for name, x in loads.items()}
        times["statics"] = time.perf_counter() - t0
    results = [respond(model, solver, n, "case", {n: 1.0}, base[n], loads[n], fy) for n in loads]
    for c in combinations(list(loads)):
        u = sum(k * base[n] for n, k in c.factors.items())
        f = Load(sum(k * loads[n].nodal for n, k in c.factors.items()),
                 sum(k * loads[n].member for n, k in c.factors.items()))
        results.append(respond(model, solver, c.name, c.kind, c.factors, u, f, fy))
    buckled = [r for r in results if r.kind != "SLS"]
    with stage(f"linear buckling, {len(buckled)} load{'s' * (len(buckled) > 1)}"):
        t0 = time.perf_counter()
        for r in buckled:
            r.buckling, r.mode = buckle(solver, r, modes)
        times["buckling"] = time.perf_counter() - t0
    return results, times


def buckle(solver, r: Result, modes: int) -> tuple[np.ndarray, np.ndarray | None]:
    """The first ``modes`` buckling factors of ``r`` and its first mode (None if none)."""
    # K_G is linear in u: solved for u scaled to 1, λ scales back (any load size works)
    scale = float(np.abs(r.u).max())
    if scale == 0:
        return np.zeros(0), None
    try:
        lam, vec = solver.buckling(r.u / scale, k=modes)
    except (RuntimeError, ArithmeticError, np.linalg.LinAlgError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise AnalysisFailed(f"linear buckling of {r.name} failed ({solver.name}: {why})") from None
    return lam / scale, (_signed(vec[:, 0]) if lam.size else None)


def _signed(mode: np.ndarray) -> np.ndarray:
    """A mode with its largest component positive: the same files from run to run."""
    return mode if mode[np.argmax(np.abs(mode))] > 0 else -mode
