"""The material benchmark's ``+dirty`` mark watches files that exist."""

from __future__ import annotations

from benchmarks.material_loo import REPO, SOURCES


def test_the_dirty_mark_names_files_that_exist() -> None:
    missing = [path for path in SOURCES if not (REPO / path).exists()]
    assert missing == []
