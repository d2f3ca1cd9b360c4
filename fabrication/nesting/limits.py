"""Bounds of the nesting options (no imports: the command line reads them for its help)."""

# Safety cap on the nesting time (s), far above any default job even on a heavily loaded
# machine (docs/benchmarks.md). Longer caps are refused: no job needs a week.
DEFAULT_TIME_LIMIT = 3600.0
MAX_TIME_LIMIT = 604_800.0
# Seeds and budgets the solver's 64-bit counters hold with room for the offsets the search
# adds (per sheet, round and part).
MAX_SEED = 2**32 - 1
MAX_EVALUATIONS = 10**9
