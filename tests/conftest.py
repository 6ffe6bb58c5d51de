"""Test-wide settings: hypothesis explores new examples locally, the same ones in CI.

CI must not turn red on an example that no one has seen before the push; a failure found
locally is kept in hypothesis' database and replayed until it is fixed.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
