"""Import SEED's long-term memory (Prolog) as ``.hrc`` source; see docs/seed.md."""

from hrcdsl.lang.seed.importer import (
    BehaviorMap,
    ImportResult,
    SeedImportError,
    Stats,
    import_seed,
    parse_behavior_map,
)
from hrcdsl.lang.seed.reader import ReadError, read_clauses

__all__ = [
    "BehaviorMap",
    "ImportResult",
    "ReadError",
    "SeedImportError",
    "Stats",
    "import_seed",
    "parse_behavior_map",
    "read_clauses",
]
