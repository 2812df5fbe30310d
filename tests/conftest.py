import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# Real field data, ocean models, tides and bathymetry live beside the repository (../shared/data);
# CI lays a copy there too.
SHARED_DATA = Path(os.environ.get("AUGDRAKE_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.fail(f"shared data folder not found at {SHARED_DATA} (set AUGDRAKE_SHARED_DATA)")
    return SHARED_DATA
