"""Test-suite settings: Hypothesis runs derandomized unless a developer asks for fresh draws."""

from __future__ import annotations

import os

from hypothesis import settings

# "ci" (the default) replays the same examples on every machine, so a green run is reproducible;
# HYPOTHESIS_PROFILE=explore draws fresh examples to hunt for new failures locally.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", derandomize=False, deadline=None, max_examples=500)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
