"""PLY headers: the ``format``, ``element`` and ``property`` lines before a file's body.

A PLY file is a header of ``element`` blocks, each with typed ``property`` lines (scalars or
``list`` properties), then the bodies of the elements in header order (read by
:mod:`perception.io.ply`). :func:`parse_ply_header` checks every header line and names the file and
line of the first that is wrong.
"""

from __future__ import annotations

from dataclasses import dataclass

from toolsmith.perception.errors import PlyFormatError
from toolsmith.worlds.files import UTF8_BOM

FORMATS: tuple[str, ...] = ("ascii", "binary_little_endian", "binary_big_endian")
"""The body formats a header may declare."""

_TYPE_NAMES: dict[str, tuple[str, str]] = {
    "i1": ("char", "int8"),
    "u1": ("uchar", "uint8"),
    "i2": ("short", "int16"),
    "u2": ("ushort", "uint16"),
    "i4": ("int", "int32"),
    "u4": ("uint", "uint32"),
    "f4": ("float", "float32"),
    "f8": ("double", "float64"),
}
"""numpy type code (no byte order) -> the two PLY spellings of that type."""

_TYPES: dict[str, str] = {name: code for code, names in _TYPE_NAMES.items() for name in names}


"""PLY type names (both spellings) to numpy type codes without byte order."""

STRUCT_CODES: dict[str, str] = dict(zip(_TYPE_NAMES, "bBhHiIfd", strict=True))
"""numpy type code -> :mod:`struct` format character."""


@dataclass(frozen=True)
class PlyProperty:
    """One ``property`` line of a PLY header.

    Attributes:
        name: The property name.
        type_code: numpy type code of the value (``"f4"``, ``"u1"``, ...), without byte order.
        count_code: For a ``list`` property the type code of its length prefix, else None.
        line: 1-based header line.
    """

    name: str
    type_code: str
    count_code: str | None
    line: int

    @property
    def is_list(self) -> bool:
        """Whether this is a ``list`` property (a length, then that many values)."""
        return self.count_code is not None


@dataclass(frozen=True)
class PlyElement:
    """One ``element`` block of a PLY header: a name, a row count and its properties."""

    name: str
    count: int
    properties: tuple[PlyProperty, ...]
    line: int

    def find(self, name: str) -> PlyProperty | None:
        """The property called ``name``, or None."""
        return next((p for p in self.properties if p.name == name), None)

    @property
    def has_lists(self) -> bool:
        """Whether any property is a list (rows then differ in length)."""
        return any(p.is_list for p in self.properties)


@dataclass(frozen=True)
class PlyHeader:
    """A parsed PLY header: the body format, the elements in order, and where the body starts."""

    format: str
    elements: tuple[PlyElement, ...]
    body_offset: int
    body_line: int


def parse_ply_header(data: bytes, name: str) -> PlyHeader:
    """Parse the header at the start of a PLY file's bytes.

    Args:
        data: The whole file.
        name: The file name, for messages.

    Returns:
        The header.

    Raises:
        PlyFormatError: A line is not ``ply``/``format``/``comment``/``obj_info``/``element``/
            ``property``, or names an unknown type, a bad count or a duplicate property.
    """
    start = len(UTF8_BOM) if data.startswith(UTF8_BOM) else 0  # an editor's mark, skipped
    end = _end_header(data)
    if not data.startswith(b"ply", start) or end < 0:
        what = "'end_header' line" if data.startswith(b"ply", start) else "'ply' magic line"
        raise PlyFormatError(f"{name}:1: not a PLY file: no {what}")
    newline = data.find(b"\n", end)
    body_offset = len(data) if newline < 0 else newline + 1
    try:
        text = data[start:end].decode("ascii")
    except UnicodeDecodeError as error:
        at = start + error.start  # the offset in the file, the mark counted
        line = data[:at].count(b"\n") + 1
        byte = data[at : at + 1].hex()
        raise PlyFormatError(
            f"{name}:{line}: header is not ASCII text: byte 0x{byte} at byte offset {at}"
        ) from None
    lines = text.split("\n")
    if lines[0].strip() != "ply":
        raise PlyFormatError(f"{name}:1: expected 'ply', got {lines[0].strip()!r}")
    fmt: str | None = None
    elements: list[tuple[str, int, int, list[PlyProperty]]] = []
    for number, raw in enumerate(lines[1:-1], start=2):
        words = raw.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format":
            fmt = _format(words, fmt, name, number)
        elif words[0] == "element":
            elements.append((*_element(words, elements, name, number), number, []))
        elif words[0] == "property":
            if not elements:
                raise PlyFormatError(f"{name}:{number}: 'property' before any 'element'")
            elements[-1][3].append(_property(words, elements[-1][3], name, number))
        else:
            raise PlyFormatError(
                f"{name}:{number}: unknown header keyword {words[0]!r} (expected format, "
                "comment, obj_info, element, property or end_header)"
            )
    if fmt is None:
        raise PlyFormatError(f"{name}: no 'format' line in the header")
    parsed = tuple(PlyElement(n, c, tuple(p), line) for n, c, line, p in elements)
    return PlyHeader(fmt, parsed, body_offset, len(lines) + 1)


def _end_header(data: bytes) -> int:
    """Offset of the ``end_header`` line (a whole line, not inside a comment), or -1."""
    at = data.find(b"\nend_header")
    while at >= 0:
        newline = data.find(b"\n", at + 1)
        rest = data[at + 11 : len(data) if newline < 0 else newline]
        if not rest.strip():
            return at + 1
        at = data.find(b"\nend_header", at + 1)
    return -1


def _format(words: list[str], previous: str | None, name: str, line: int) -> str:
    """The body format of a ``format <kind> 1.0`` line."""
    if previous is not None:
        raise PlyFormatError(f"{name}:{line}: a second 'format' line")
    if len(words) != 3 or words[1] not in FORMATS:
        raise PlyFormatError(
            f"{name}:{line}: expected 'format <{'|'.join(FORMATS)}> 1.0', got {' '.join(words)!r}"
        )
    if words[2] != "1.0":
        raise PlyFormatError(f"{name}:{line}: unsupported PLY version {words[2]!r} (expected 1.0)")
    return words[1]


def _element(
    words: list[str], elements: list[tuple[str, int, int, list[PlyProperty]]], name: str, line: int
) -> tuple[str, int]:
    """The name and row count of an ``element <name> <count>`` line."""
    if len(words) != 3:
        raise PlyFormatError(f"{name}:{line}: expected 'element <name> <count>'")
    if any(words[1] == e[0] for e in elements):
        raise PlyFormatError(f"{name}:{line}: element {words[1]!r} declared twice")
    try:
        count = int(words[2])
    except ValueError:
        count = -1
    if count < 0:
        raise PlyFormatError(
            f"{name}:{line}: element {words[1]!r}: expected a row count >= 0, got {words[2]!r}"
        )
    return words[1], count


def _property(words: list[str], previous: list[PlyProperty], name: str, line: int) -> PlyProperty:
    """A ``property <type> <name>`` or ``property list <count type> <type> <name>`` line."""
    is_list = len(words) > 1 and words[1] == "list"
    expected = 5 if is_list else 3
    if len(words) != expected:
        form = "list <count type> <type> <name>" if is_list else "<type> <name>"
        raise PlyFormatError(f"{name}:{line}: expected 'property {form}', got {' '.join(words)!r}")
    types = words[2:4] if is_list else words[1:2]
    for type_name in types:
        if type_name not in _TYPES:
            raise PlyFormatError(
                f"{name}:{line}: unknown property type {type_name!r} (known: {', '.join(_TYPES)})"
            )
    count_code = _TYPES[words[2]] if is_list else None
    if count_code is not None and count_code[0] == "f":
        raise PlyFormatError(
            f"{name}:{line}: a list length type must be an integer, got {words[2]}"
        )
    if any(p.name == words[-1] for p in previous):
        raise PlyFormatError(f"{name}:{line}: property {words[-1]!r} declared twice")
    return PlyProperty(words[-1], _TYPES[types[-1]], count_code, line)
