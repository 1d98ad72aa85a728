"""What a suite's truth depends on, recorded before its build starts: code, thresholds, skills.

A suite's truth is what the skills and the props' thresholds did in physics, so a suite is only
meaningful with the code and the numbers it was built with. :func:`frozen_parameters` gathers
them: the code version; every prop kind's default parameters (the use thresholds among them);
every numeric constant (numbers, and tuples and mappings of them) of the skill modules
(``manipulation/skills``), of the suite draw (``worlds/suites``) and of the verification; and
the SHA-256 of every source and data file of ``worlds/`` and ``manipulation/`` (the physics, the
arm, the objects, the foreign objects' declarations, the props), of the verification and the
build's draw loop, and of every mesh and URDF the foreign objects are built from; and the
installed pybullet and numpy versions. ``suite build`` writes them to
``parameters.json`` before the first scene and refuses to resume a build whose recorded
parameters or sources differ from the code's: nothing is tuned after a build starts.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json
import math
import pkgutil
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.json_files import read_json_if_any, write_json_atomic
from toolsmith.executive.lab.results_identity import code_version
from toolsmith.executive.lab.suite_manifest import PARAMETERS_FILE, check_not_updating

_MODULES = ("toolsmith.worlds.suites", "toolsmith.executive.lab.scene_verification")
"""Modules whose constants decide how scenes are drawn and judged, besides the skills."""


def _numeric(value: object) -> Any:
    """Return ``value`` as JSON when it is a number, or a tuple or mapping of them; else None."""
    if isinstance(value, bool) or (isinstance(value, int | float) and math.isfinite(value)):
        return value
    if isinstance(value, tuple) and value:
        items = [_numeric(v) for v in value]
        return items if all(i is not None for i in items) else None
    if isinstance(value, Mapping) and value:
        pairs = {str(k): _numeric(v) for k, v in value.items()}
        return dict(sorted(pairs.items())) if all(v is not None for v in pairs.values()) else None
    return None


def _constants(module_name: str) -> dict[str, Any]:
    """Return a module's UPPER_CASE numeric constants (numbers, tuples and mappings of them)."""
    module = importlib.import_module(module_name)
    out: dict[str, Any] = {}
    for name, value in sorted(vars(module).items()):
        if name.isupper() and not name.startswith("_") and _numeric(value) is not None:
            out[name] = _numeric(value)
    return out


SOURCE_PACKAGES = ("worlds", "manipulation")
"""The project folders whose every file the truth depends on (built suites aside)."""

SOURCE_FILES = ("executive/lab/scene_verification.py", "executive/lab/suite_build.py")
"""Files outside them the truth depends on: how trials are judged and how draws are made."""

_BUILT_SUITES = "worlds/data/suites/"
"""Where built suites are shipped: what a build writes, not what it depends on."""

_SOURCE_SUFFIXES = (".py", ".json", ".pddl", ".urdf", ".obj")


def source_digests(root: Path | None = None) -> dict[str, str]:
    """Return the SHA-256 of the files of :data:`SOURCE_PACKAGES` and :data:`SOURCE_FILES`.

    Args:
        root: The project root; default the one this module is in.

    Returns:
        Path relative to the root -> hex digest, sorted.
    """
    base = root or Path(__file__).resolve().parents[2]
    out = {}
    for package in SOURCE_PACKAGES:
        for path in sorted((base / package).rglob("*")):
            name = path.relative_to(base).as_posix()
            if name.startswith(_BUILT_SUITES) or "__pycache__" in path.parts:
                continue
            if path.is_file() and path.suffix in _SOURCE_SUFFIXES:
                out[name] = hashlib.sha256(path.read_bytes()).hexdigest()
    for name in SOURCE_FILES:
        out[name] = hashlib.sha256((base / name).read_bytes()).hexdigest()
    return dict(sorted(out.items()))


def _skill_modules() -> list[str]:
    """Return the names of every module of ``manipulation.skills``."""
    package = importlib.import_module("toolsmith.manipulation.skills")
    return sorted(f"{package.__name__}.{m.name}" for m in pkgutil.iter_modules(package.__path__))


def _prop_defaults() -> dict[str, dict[str, Any]]:
    """Return every prop kind's default parameters (thresholds among them)."""
    from toolsmith.worlds.props.registry import PROP_KINDS

    out = {}
    for kind, prop in sorted(PROP_KINDS.items()):
        defaults = prop.params_type()
        out[kind] = {f.name: getattr(defaults, f.name) for f in dataclasses.fields(defaults)}
    return out


def frozen_parameters() -> dict[str, Any]:
    """Return what a suite build depends on: code version, prop defaults, skill constants.

    The code version's commit is left out of the comparison of :func:`check_parameters`
    (a commit that changes none of these numbers does not change the truth), but recorded.
    """
    version = code_version()
    modules = [*_skill_modules(), *_MODULES]
    return {
        "code": {"version": version.version, "commit": version.commit},
        "props": _prop_defaults(),
        "constants": {name: _constants(name) for name in modules},
        "sources": source_digests(),
        "meshes": mesh_digests(),
        "environment": environment(),
    }


ENVIRONMENT_PACKAGES = ("pybullet", "numpy")
"""The installed packages whose versions the physics' numbers depend on."""


def environment() -> dict[str, str]:
    """Return the installed version of each of :data:`ENVIRONMENT_PACKAGES`."""
    from importlib.metadata import version

    return {name: version(name) for name in ENVIRONMENT_PACKAGES}


def mesh_digests() -> dict[str, str]:
    """Return the SHA-256 of every file a foreign object is built from, outside the project.

    The YCB objects (``../shared/data/meshes/ycb``) and the pybullet wheel's meshes are not
    under ``worlds/``: their URDFs, collision and visual meshes are hashed here, keyed by family
    and the path inside it. Families whose folders are absent are left out (a build refuses to
    draw without them).
    """
    from toolsmith.worlds.catalogue import load_catalogue
    from toolsmith.worlds.foreign import family_folder, missing_families

    absent = set(missing_families())
    out = {}
    for spec in load_catalogue(foreign=not absent).values():
        if spec.mesh is None or spec.family in absent:
            continue
        folder = family_folder(spec.family).resolve()
        files = {folder / spec.source, Path(spec.mesh.collision_file), Path(spec.mesh.visual_file)}
        for path in files:
            resolved = path.resolve()
            inside = resolved.is_relative_to(folder)
            key = resolved.relative_to(folder).as_posix() if inside else resolved.name
            out[f"{spec.family}/{key}"] = hashlib.sha256(resolved.read_bytes()).hexdigest()
    return dict(sorted(out.items()))


COMPARED = ("props", "constants", "sources", "meshes", "environment")
"""The sections :func:`check_parameters` compares (the code's commit is recorded, not compared)."""


def write_parameters(folder: Path, parameters: Mapping[str, Any]) -> None:
    """Write ``parameters.json`` into a suite folder."""
    write_json_atomic(folder / PARAMETERS_FILE, dict(parameters))


def check_parameters(
    folder: Path, parameters: Mapping[str, Any], option: str = "--out", hint: str | None = None
) -> None:
    """Refuse to resume a build (or rewrite its truth) whose recorded parameters differ.

    Args:
        folder: The suite folder (no ``parameters.json``: nothing to check).
        parameters: The code's :func:`frozen_parameters`.
        option: The option that named the folder, for the message.
        hint: What the user may do instead (default: give another folder).

    Raises:
        ExecutiveError: One line naming the first differing parameter; or an unreadable file.
    """
    differences = parameter_differences(folder, parameters, option)
    if differences is None:
        return
    check_not_updating(folder, option)
    if differences:
        path = folder / PARAMETERS_FILE
        advice = hint or f"nothing may change during a build; give another {option} folder"
        raise ExecutiveError(
            f"{option}: {folder} was built with other parameters ({differences[0]}; see "
            f"{path}): {advice}"
        )


def parameter_differences(
    folder: Path, parameters: Mapping[str, Any], option: str = "--suite"
) -> list[str] | None:
    """Return how a suite's recorded parameters differ from ``parameters``, section by section.

    What ``bench sim`` tells its user: a suite whose truth was verified under other code or
    other meshes may hold working pairs this code's physics would not find.

    Args:
        folder: The suite folder.
        parameters: The code's :func:`frozen_parameters`.
        option: The option that named the folder, for an error's message.

    Returns:
        None when the folder records no parameters; else every difference, section by section
        of :data:`COMPARED` (empty: they match).

    Raises:
        ExecutiveError: An unreadable or malformed ``parameters.json``.
    """
    path = folder / PARAMETERS_FILE
    held = read_json_if_any(path, option)
    if held is None:
        return None
    if not isinstance(held, dict):
        raise ExecutiveError(f"{option}: {path}: expected an object, got {type(held).__name__}")
    now = json.loads(json.dumps(dict(parameters)))  # tuples as lists, as the file holds them
    return [found for key in COMPARED for found in _differences(held.get(key), now.get(key), key)]


def _differences(held: Any, now: Any, where: str) -> Iterator[str]:
    """Yield the path of every difference between two JSON-like values, in sorted key order."""
    if isinstance(held, dict) and isinstance(now, dict):
        for key in sorted(set(held) | set(now)):
            if key not in held or key not in now:
                yield f"{where}.{key} only in {'the code' if key in now else 'the folder'}"
            else:
                yield from _differences(held[key], now[key], f"{where}.{key}")
    elif held is None and isinstance(now, dict):
        yield f"{where} not recorded in the folder"
    elif held != now:
        yield f"{where} was {held!r}, is {now!r}"
