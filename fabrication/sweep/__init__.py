"""Design sweeps: hundreds of variants of one case through the pipeline's stages, on Dask.

:func:`read_spec` reads a SPEC.toml (:mod:`.spec`; format in ``docs/sweep.md``),
:func:`run_sweep` runs its variants (:mod:`.driver`: a local cluster, an existing scheduler or
this process) into content-addressed variant folders (:mod:`.variant`), and writes
``results.parquet``, ``results.csv``, the plots and ``summary.html`` (:mod:`.table`,
:mod:`.plots`).
"""

from __future__ import annotations

from .driver import SweepOutcome, run_sweep
from .spec import SweepSpec, read_spec

__all__ = ["SweepOutcome", "SweepSpec", "read_spec", "run_sweep"]
