"""Test-suite settings shared by every module.

Hypothesis runs derandomized (its examples follow from the test's source, not from a clock), so
a test run is reproducible on any machine: the same seed gives the same result, for the property
tests as for everything else in symlib.
"""

from hypothesis import settings

settings.register_profile("symlib", derandomize=True, database=None, deadline=None)
settings.load_profile("symlib")
