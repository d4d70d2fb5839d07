from pathlib import Path

import pytest

import slider_twin as st

REPO = Path(__file__).resolve().parents[2]
FIXTURES = REPO / "tests" / "fixtures" / "base"


@pytest.fixture
def hold():
    """The hold fixture (motion capture with noise, jitter, drops), shortened to 20 s."""
    return st.Scenario.load(str(FIXTURES / "hold_noload.toml")).edit({"duration_s": 20.0})
