"""One set of BLAS kernels on every x86-64 machine, so that a run's numbers do not depend on it.

numpy's OpenBLAS chooses its kernels by the CPU when it loads (SkylakeX on an Intel CPU with
AVX-512, Haswell on others), unless ``OPENBLAS_CORETYPE`` names them. The kernels round the last
bits differently. Inverse kinematics and time-parameterised trajectories go through them, and a
few seconds of contact physics later an outcome near its threshold can go the other way: an egg
that only just turns, a ladle that lands exactly the spheres once needed. The suites were first
verified with SkylakeX kernels (OpenBLAS's own choice on the machine of 2026-12-15). The
machine of 2026-12-20 sets ``OPENBLAS_CORETYPE=Haswell`` in its environment; there the same
verification kept 24 of adapt-sim's 30 scenes, and with SkylakeX forced it reproduced the
numbers stored then to every digit. paper-sim and adapt-sim have since been verified (and
adapt-sim partly redrawn) under Haswell, and faults-sim derived again from paper-sim.

:func:`pin_blas_kernels` sets ``OPENBLAS_CORETYPE=Haswell`` (AVX2 and FMA, which nearly every
x86-64 CPU in use has) and ``OPENBLAS_L2_SIZE`` before numpy is imported, unless the user set
them. The entry points call it first thing (the ``toolsmith`` command, the benchmarks'
package and the test configuration); importing a project package changes nothing. Child
processes inherit the variables. This module imports only the standard library.
"""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path

CORE_VAR = "OPENBLAS_CORETYPE"
"""The variable OpenBLAS reads at load time to force a kernel family."""

L2_VAR = "OPENBLAS_L2_SIZE"
"""The L2 cache size (KiB) OpenBLAS blocks its kernels for."""

PINNED_CORE = "Haswell"
"""The kernel family forced: AVX2 and FMA."""

PINNED_L2_KIB = "512"
"""The L2 size given to OpenBLAS (the value of the machine the results were measured on)."""

PINNED_CORE_FLAGS = frozenset({"avx2", "fma"})
"""The CPU flags (``/proc/cpuinfo`` names) the pinned kernels need."""


def cpu_flags(cpuinfo: Path = Path("/proc/cpuinfo")) -> frozenset[str]:
    """Return the first processor's flags, or none when the file is absent or unreadable."""
    try:
        text = cpuinfo.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return frozenset()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "flags":
            return frozenset(value.split())
    return frozenset()


def pin_blas_kernels(flags: frozenset[str] | None = None) -> str | None:
    """Set the OpenBLAS variables for this process and its children, if they can still matter.

    Args:
        flags: The CPU's flags; default :func:`cpu_flags`.

    Returns:
        The kernel family in force by ``OPENBLAS_CORETYPE``: the user's own setting when there
        is one, else the one set here; None when nothing was set (numpy already imported, so
        the kernels are chosen already; not x86-64; the CPU lacks AVX2 or FMA).
    """
    if CORE_VAR in os.environ:
        return os.environ[CORE_VAR]
    if "numpy" in sys.modules or platform.machine().lower() not in ("x86_64", "amd64"):
        return None
    if not (flags if flags is not None else cpu_flags()) >= PINNED_CORE_FLAGS:
        return None
    os.environ[CORE_VAR] = PINNED_CORE
    os.environ.setdefault(L2_VAR, PINNED_L2_KIB)
    return PINNED_CORE
