"""Shared set-up of the test suite."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _fresh_verdicts():
    """Every test judges trajectories anew: the verdicts remembered per trajectory
    (``comfort_planner.verification.checks``) are forgotten before it runs, so a plan
    shared between tests (``_planned.py``) never carries another test's verdict."""
    from comfort_planner.verification import checks

    checks._VERDICTS.clear()
    yield
