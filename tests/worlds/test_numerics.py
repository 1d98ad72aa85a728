"""The BLAS kernel pin: CPU flags, the variables set before numpy loads, a user's setting kept."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from toolsmith.worlds.numerics import (
    CORE_VAR,
    L2_VAR,
    PINNED_CORE,
    PINNED_CORE_FLAGS,
    cpu_flags,
    pin_blas_kernels,
)

REPO = Path(__file__).resolve().parents[2]


def _python(code: str, **env: str) -> str:
    """Run ``code`` in a fresh interpreter without the OpenBLAS variables (plus ``env``)."""
    clean = {k: v for k, v in os.environ.items() if k not in (CORE_VAR, L2_VAR)}
    done = subprocess.run(
        [sys.executable, "-c", code],
        env={**clean, "OPENBLAS_VERBOSE": "2", **env},
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    return done.stdout + done.stderr


def test_cpu_flags_reads_the_first_processor(tmp_path: Path) -> None:
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nflags\t\t: fpu avx2 fma\n\nprocessor\t: 1\nflags : sse\n")
    assert cpu_flags(info) == frozenset({"fpu", "avx2", "fma"})
    assert cpu_flags(tmp_path / "absent") == frozenset()


def test_importing_the_packages_changes_no_environment() -> None:
    out = _python(
        "import os, toolsmith.worlds, toolsmith.planner, toolsmith.perception, "
        "toolsmith.manipulation, toolsmith.executive; "
        "print('set', os.environ.get('OPENBLAS_CORETYPE'))"
    )
    assert "set None" in out


ENTRY = (
    "import os, sys\n"
    "from toolsmith.executive.cli.main import main\n"
    "main(['plan'])\n"
    "import numpy\n"
    "print('set', os.environ['OPENBLAS_CORETYPE'])\n"
)


@pytest.mark.skipif(not cpu_flags() >= PINNED_CORE_FLAGS, reason="this CPU lacks AVX2 or FMA")
def test_the_cli_entry_pins_numpys_kernels() -> None:
    out = _python(ENTRY)
    assert f"Core: {PINNED_CORE}" in out
    assert f"set {PINNED_CORE}" in out


def test_a_users_own_setting_is_kept() -> None:
    out = _python(ENTRY, OPENBLAS_CORETYPE="Prescott")
    assert "set Prescott" in out


def test_nothing_is_set_once_numpy_is_loaded_or_without_avx2(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import numpy  # noqa: F401  (loaded: its kernels are chosen already)

    monkeypatch.delenv(CORE_VAR, raising=False)
    assert pin_blas_kernels() is None
    assert CORE_VAR not in os.environ
    monkeypatch.delitem(sys.modules, "numpy")
    assert pin_blas_kernels(frozenset({"sse2"})) is None
    assert CORE_VAR not in os.environ
