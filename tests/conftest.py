"""Test configuration: property tests are derandomised, so that every run (and CI) tries the same
examples and a failure is reproducible; run with HYPOTHESIS_PROFILE=explore for fresh random ones."""

import os

from hypothesis import settings

settings.register_profile("reproducible", derandomize=True, database=None, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "reproducible"))
