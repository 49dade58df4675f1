"""Dotted keys into a resolved scenario: read, set, and apply a set of overrides.

The dotted keys themselves are :mod:`.keys` (plain dictionaries); applying a set of them to a
scenario, read back by the one scenario reader, is :func:`~cooppin.scenario.spec.apply_overrides`.
Both are here under the names they always had.
"""

from cooppin.scenario.keys import flatten, get_path, set_path
from cooppin.scenario.spec import apply_overrides

__all__ = ["apply_overrides", "flatten", "get_path", "set_path"]
