"""Shared fixtures: the default material (paper Table 2) and small clusters."""

import pytest

from agglodem.physics.materials import Material


@pytest.fixture
def material():
    return Material()
