"""Reference data (``../shared/data``): tests that read it carry ``@pytest.mark.data(PATH)``.

Without the data they are skipped, and only they; with ``LIGHTSIM_REQUIRE_DATA=1`` (set by
``.ci/run`` wherever ``../shared/data`` exists) a missing data folder fails
them instead, so CI cannot pass by skipping.
"""

import os
from pathlib import Path

import pytest

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def pytest_runtest_setup(item):
    for marker in item.iter_markers(name="data"):
        path = Path(marker.args[0])
        if path.exists():
            continue
        message = f"reference data absent: {path}"
        if os.environ.get("LIGHTSIM_REQUIRE_DATA"):
            pytest.fail(message + " (LIGHTSIM_REQUIRE_DATA is set)", pytrace=False)
        pytest.skip(message)
