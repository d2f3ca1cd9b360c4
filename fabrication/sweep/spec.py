"""The sweep's SPEC.toml: a base case, the axes over its options, the stages and the metrics.

A SPEC names one table per stage it runs (``[inflate]``, ``[generate]``, ``[check]``,
``[export]``, ``[nest]``) with that stage's options, spelled as on the command line with ``_``
for ``-``; an ``[axes]`` table whose keys are ``"stage.option"`` and whose values are lists or
ranges (``{start, stop, step}`` or ``{start, stop, num}``); and at the top ``stages``,
``metrics``, ``keep`` and ``pareto``. The variants are the Cartesian product of the axes in the
order they are written (the last axis varies fastest), so the same SPEC always gives the same
variants in the same order. Every error names the SPEC file and the key (one line, exit 2).
"""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scmc.errors import SCMCError

STAGES = ("inflate", "generate", "check", "export", "nest")
SURFACES = ("unduloid", "trinoid", "noid", "mesh")

# The options of each stage and the kind of value each takes: "float", "int", "bool", "str",
# "path" (a file, relative to the SPEC), "int2"/"float2" (a pair), or a tuple of choices.
_UNDULOID = {"neck": "float", "cells": "int2", "step": "float", "scale": "float", "units": ("m", "mm"),
             "t": "float", "centre": "str", "sheet": ("plus", "minus")}
_NOID = {"ends": "int", "cells": "int2", "end_angle": "float", "t": "float", "scale": "float",
         "units": ("m", "mm"), "half": "bool", "folds": "bool"}
_MESH = {"file": "path", "cells": "int", "edge_length": "float", "step": "float", "t": "float",
         "max_h_spread": "float", "units": ("m", "mm"), "hopf_fit": "bool", "synclastic_core": "bool"}
OPTIONS: dict[str, dict[str, Any]] = {
    "inflate": {"boundary": "path", "volume": "float", "mean_curvature": "float", "height": "float",
                "edge_length": "float"},
    "generate:unduloid": _UNDULOID, "generate:trinoid": {k: v for k, v in _NOID.items() if k != "ends"},
    "generate:noid": _NOID, "generate:mesh": _MESH,
    "check": {"tol": "float", "beam_height": "float"},
    "export": {"formats": "str", "beam_height": "float", "beam_width": "float", "joint": "float",
               "glass_thickness": "float", "type_tol": "float", "step_writer": ("direct", "cadquery"),
               "force": "bool", "glb": "bool", "preview": "bool"},
    "nest": {"sheet": "float2", "spacing": "float", "trim": "float",
             "rotations": ("free", "90", "none"), "allow_mirror": "bool", "time_limit": "float",
             "seed": "int", "evaluations": "int", "method": ("sparrow", "shelf")},
}
_TOP = ("stages", "metrics", "keep", "plots", "pareto", "axes", *STAGES)


@dataclass(frozen=True)
class SweepSpec:
    """A parsed SPEC: every variant is ``base`` with one value of each axis put in."""

    path: Path
    stages: tuple[str, ...]
    base: dict[str, dict[str, Any]]          # stage -> option -> value (paths made absolute)
    axes: dict[str, list[Any]]               # "stage.option" -> values, in SPEC order
    metrics: tuple[str, ...]
    keep: tuple[str, ...] = ()               # stages whose files stay in the variant folder
    pareto: tuple[str, str] | None = None    # two metrics; "max:" before a name maximises it
    plots: tuple[str, ...] | None = None     # metrics drawn against the axes (None: those that vary)
    inputs: dict[str, Path] = field(default_factory=dict)   # "stage.option" -> file

    @property
    def surface(self) -> str | None:
        return self.base.get("generate", {}).get("surface")

    def variants(self) -> list[dict[str, Any]]:
        """One ``{"stage.option": value}`` per variant, the last axis varying fastest."""
        names = list(self.axes)
        return [dict(zip(names, values)) for values in itertools.product(*self.axes.values())]

    def options(self, params: dict[str, Any]) -> dict[str, dict[str, Any]]:
        """The options of every stage for the variant ``params``."""
        out = {stage: dict(opts) for stage, opts in self.base.items()}
        for key, value in params.items():
            stage, option = key.split(".", 1)
            out.setdefault(stage, {})[option] = value
        return out


def fail(path: Path, where: str, what: str) -> SCMCError:
    return SCMCError(f"{path}: {where}: {what}")


def read_spec(path: str | Path) -> SweepSpec:
    """Read and check ``path``; :class:`SCMCError` names the first thing wrong."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SCMCError(f"cannot read {path}: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SCMCError(f"{path}: not a TOML file: {exc}") from None
    return parse_spec(data, path)


def parse_spec(data: dict[str, Any], path: Path) -> SweepSpec:
    """Check the parsed TOML ``data`` of the SPEC ``path`` and build the :class:`SweepSpec`."""
    for key in data:
        if key not in _TOP:
            raise fail(path, key, f"unknown key (expected one of {', '.join(_TOP)})")
    stages = _stages(data, path)
    base: dict[str, dict[str, Any]] = {}
    for stage in stages:
        table = data.get(stage, {})
        if not isinstance(table, dict):
            raise fail(path, stage, "expected a table of options")
        base[stage] = {}
        for option, value in table.items():
            base[stage][option] = check_value(path, stage, option, value, base[stage], stages)
    for stage in STAGES:
        if stage in data and stage not in stages:
            raise fail(path, stage, "options for a stage not among 'stages'")
    axes = _axes(data.get("axes", {}), path, base, stages)
    _needs(path, stages, base, axes)
    from .metrics import check_metrics

    metrics = check_metrics(path, data.get("metrics"), stages)
    keep = tuple(_names(path, "keep", data.get("keep", []), stages, "stage"))
    pareto = _pareto(path, data.get("pareto"), metrics)
    plots = None if "plots" not in data else tuple(_names(path, "plots", data["plots"], metrics, "kept metric"))
    inputs = {f"{s}.{o}": v for s, opts in base.items() for o, v in opts.items() if isinstance(v, Path)}
    return SweepSpec(path, stages, base, axes, metrics, keep, pareto, plots, inputs)


def _stages(data: dict[str, Any], path: Path) -> tuple[str, ...]:
    names = _names(path, "stages", data.get("stages"), STAGES, "stage")
    if not names:
        raise fail(path, "stages", "give the stages to run, e.g. stages = [\"generate\", \"check\"]")
    return tuple(s for s in STAGES if s in names)   # the pipeline's order, whatever was written


def _names(path: Path, key: str, value: Any, allowed: tuple[str, ...], what: str) -> list[str]:
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise fail(path, key, f"expected a list of {what} names")
    for v in value:
        if v not in allowed:
            raise fail(path, key, f"unknown {what} {v!r} (expected one of {', '.join(allowed)})")
    return value


def option_table(stage: str, surface: str | None) -> dict[str, Any]:
    return OPTIONS[f"generate:{surface}"] if stage == "generate" else OPTIONS[stage]


def check_value(path: Path, stage: str, option: str, value: Any, opts: dict[str, Any],
                stages: tuple[str, ...]) -> Any:
    """``value`` of ``stage.option`` checked against its kind (paths made absolute)."""
    where = f"{stage}.{option}"
    if stage == "generate" and option == "surface":
        if value not in SURFACES:
            raise fail(path, where, f"expected one of {', '.join(SURFACES)}, got {value!r}")
        return value
    if stage == "generate" and "surface" not in opts:
        raise fail(path, "generate", "give 'surface' first (unduloid, trinoid, noid or mesh)")
    table = option_table(stage, opts.get("surface"))
    if option not in table:
        raise fail(path, where, f"unknown option (expected one of {', '.join(sorted(table))})")
    kind = table[option]
    ok = _kind_ok(kind, value)
    if not ok:
        expected = f"one of {', '.join(kind)}" if isinstance(kind, tuple) else _KIND_TEXT[kind]
        raise fail(path, where, f"expected {expected}, got {value!r}")
    if kind == "path":
        file = (path.parent / value).resolve()
        if not file.is_file():
            raise fail(path, where, f"no such file {value}")
        return file
    if kind in ("int2", "float2"):
        return list(value)
    return float(value) if kind == "float" else value


_KIND_TEXT = {"float": "a finite number", "int": "a whole number", "bool": "true or false",
              "str": "a string", "path": "a file name", "int2": "two whole numbers",
              "float2": "two numbers"}


def _kind_ok(kind: Any, value: Any) -> bool:
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(kind, tuple):
        return value in kind
    if kind == "float":
        return number and math.isfinite(value)
    if kind == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "bool":
        return isinstance(value, bool)
    if kind in ("str", "path"):
        return isinstance(value, str) and value != ""
    inner = "int" if kind == "int2" else "float"
    return isinstance(value, list) and len(value) == 2 and all(_kind_ok(inner, v) for v in value)


def _axes(table: Any, path: Path, base: dict[str, dict[str, Any]],
          stages: tuple[str, ...]) -> dict[str, list[Any]]:
    if not isinstance(table, dict):
        raise fail(path, "axes", "expected a table of \"stage.option\" = values")
    axes = {}
    for key, raw in table.items():
        stage, _, option = key.partition(".")
        if stage not in stages:
            raise fail(path, f"axes.{key}", f"not an option of a stage run (stages: {', '.join(stages)})")
        if option == "surface":
            raise fail(path, f"axes.{key}", "the surface is not an axis: one sweep per surface")
        values = axis_values(path, key, raw)
        axes[key] = [check_value(path, stage, option, v, base[stage], stages) for v in values]
        if len(set(map(repr, axes[key]))) != len(axes[key]):
            raise fail(path, f"axes.{key}", "a value is repeated")
    return axes


def axis_values(path: Path, key: str, raw: Any) -> list[Any]:
    """A list as written, or a range: ``{start, stop, step}`` (stop included when reached)
    or ``{start, stop, num}`` (evenly spaced, both ends included); values rounded to 12
    significant digits so that 0.1 + 0.2 is written 0.3."""
    where = f"axes.{key}"
    if isinstance(raw, list):
        if not raw:
            raise fail(path, where, "empty axis: give at least one value")
        return raw
    if not isinstance(raw, dict) or set(raw) not in ({"start", "stop", "step"}, {"start", "stop", "num"}):
        raise fail(path, where, "expected a list or a range {start, stop, step} or {start, stop, num}")
    if not all(_kind_ok("float", v) for v in raw.values()):
        raise fail(path, where, "range bounds must be finite numbers")
    start, stop = raw["start"], raw["stop"]
    if "num" in raw:
        num = raw["num"]
        if not isinstance(num, int) or num < 1:
            raise fail(path, where, f"num must be a whole number >= 1, got {num}")
        values = [start + (stop - start) * k / (num - 1) for k in range(num)] if num > 1 else [start]
    else:
        step = raw["step"]
        count = math.floor((stop - start) / step * (1 + 1e-12) + 1e-9) + 1 if step else 0
        if count < 1:
            raise fail(path, where, f"empty axis: no value from {start} to {stop} by {step}")
        values = [start + k * step for k in range(count)]
    if all(isinstance(v, int) for v in raw.values()):
        return [int(v) for v in values]
    return [float(f"{v:.12g}") for v in values]


def _needs(path: Path, stages: tuple[str, ...], base: dict[str, dict[str, Any]],
           axes: dict[str, list[Any]]) -> None:
    """What each stage needs from the SPEC or from the stage before it."""
    given = {s: set(base.get(s, {})) | {k.split(".", 1)[1] for k in axes if k.startswith(s + ".")}
             for s in stages}
    if "inflate" in stages:
        if "boundary" not in given["inflate"]:
            raise fail(path, "inflate", "give the boundary file: boundary = \"window.json\"")
        if len(given["inflate"] & {"volume", "mean_curvature", "height"}) != 1:
            raise fail(path, "inflate", "give exactly one of volume, mean_curvature, height")
    surface = base.get("generate", {}).get("surface")
    if "generate" in stages:
        if surface is None:
            raise fail(path, "generate", "give 'surface' (unduloid, trinoid, noid or mesh)")
        if surface == "mesh" and ("inflate" in stages) == ("file" in given["generate"]):
            raise fail(path, "generate", "a mesh surface comes from 'inflate' or from 'file', one of them")
        if surface != "mesh" and "inflate" in stages:
            raise fail(path, "generate", "an inflated film is generated with surface = \"mesh\"")
        if surface == "unduloid" and not {"neck", "cells", "step"} <= given["generate"]:
            raise fail(path, "generate", "an unduloid needs neck, cells and step")
        if surface == "mesh" and len(given["generate"] & {"cells", "edge_length", "step"}) != 1:
            raise fail(path, "generate", "a mesh needs exactly one of cells, edge_length, step")
    elif "inflate" in stages and len(stages) > 1:
        raise fail(path, "stages", "a film reaches check, export or nest through 'generate'")
    for stage in ("check", "export", "nest"):
        if stage in stages and "generate" not in stages:
            raise fail(path, "stages", f"'{stage}' needs 'generate' (the mesh it works on)")


def _pareto(path: Path, value: Any, metrics: tuple[str, ...]) -> tuple[str, str] | None:
    if value is None:
        return None
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, str) for v in value)):
        raise fail(path, "pareto", "expected two metric names, e.g. [\"panels\", \"max:sheets\"]")
    for name in value:
        if name.removeprefix("max:") not in metrics:
            raise fail(path, "pareto", f"{name!r} is not among the metrics kept")
    return value[0], value[1]
