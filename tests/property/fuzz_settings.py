"""Example budgets of the property-based tests.

``RAIL_DYN_FUZZ=long`` (``make fuzz``) raises them; the default keeps ``make test`` bounded
(the cheap parse/validate paths: hundreds of examples in seconds; the physics: a few random
profiles, each building a soil table).
"""

import os

from hypothesis import HealthCheck, settings

LONG = os.environ.get("RAIL_DYN_FUZZ", "") == "long"

CHEAP_EXAMPLES = 2500 if LONG else 100
"""Per test over the parse/validate paths (≥ 10 000 in total with ``make fuzz``)."""
FILE_EXAMPLES = 400 if LONG else 20
"""Per test that writes files and runs the CLI in-process."""
PHYSICS_EXAMPLES = 30 if LONG else 3
"""Random valid soil profiles solved with the moving solver (≈ 1–15 s each)."""

_common = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                     HealthCheck.function_scoped_fixture,
                                                     HealthCheck.data_too_large,
                                                     HealthCheck.filter_too_much])
CHEAP = settings(max_examples=CHEAP_EXAMPLES, **_common)
FILES = settings(max_examples=FILE_EXAMPLES, **_common)
PHYSICS = settings(max_examples=PHYSICS_EXAMPLES, **_common)
