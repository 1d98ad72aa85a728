"""The drop test of the foreign objects: the shipped resting rotations hold, the file untouched."""

from __future__ import annotations

import pytest

from benchmarks.foreign_rest import main
from toolsmith.worlds import foreign


@pytest.mark.skipif(bool(foreign.missing_families()), reason="foreign mesh folders absent")
def test_every_declared_object_rests_where_it_is_dropped(
    capsys: pytest.CaptureFixture[str],
) -> None:
    before = foreign.FOREIGN_FILE.read_bytes()
    assert main(["--rounds", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == ["round 0: 0 not at rest []"]  # no second round: nothing moved
    assert foreign.FOREIGN_FILE.read_bytes() == before
