import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def realdata_dir() -> Path:
    """The real-data folder: $REALDATA (relative paths from the repository root) or ../shared/realdata."""
    env = os.environ.get("REALDATA")
    if env:
        p = Path(env)
        return p if p.is_absolute() else (REPO / p).resolve()
    return REPO.parent / "shared" / "realdata"


@pytest.fixture
def realdata():
    d = realdata_dir()
    if not d.is_dir():
        pytest.skip(f"real recordings not found at {d} (set REALDATA=DIR); real-data checks skipped")
    return d
