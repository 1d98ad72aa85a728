"""Fixtures of the planner.pddl tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from pddl_texts import domain_text, write

from toolsmith.planner.pddl.model import Domain
from toolsmith.planner.pddl.parsing import parse_domain


@pytest.fixture
def blocks(tmp_path: Path) -> Domain:
    """The blocks domain of :func:`pddl_texts.domain_text`, parsed."""
    return parse_domain(write(tmp_path, "domain.pddl", domain_text()))
