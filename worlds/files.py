"""The project's text files: read as UTF-8 with a clear error, written atomically, checked first.

Every package above ``worlds`` reads and writes its files through here:

- :func:`read_text` decodes UTF-8 (a leading byte-order mark allowed); a byte that is not UTF-8
  is one :class:`~toolsmith.worlds.errors.FileAccessError` naming the file and the byte offset.
- :func:`write_atomic` writes a temporary file in the target's folder, syncs it to disk and
  renames it over the target, so a crash, a signal or a full disk never leaves a half-written
  file and keeps the previous one; the temporary file is removed on failure.
- :func:`check_output_file` and :func:`check_output_folder` refuse an output path that cannot be
  written (a folder where a file is meant, a path under a file, a read-only folder) before a
  command computes anything.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from pathlib import Path

from toolsmith.worlds.errors import FileAccessError

__all__ = [
    "UTF8_BOM",
    "check_output_file",
    "check_output_folder",
    "decode_text",
    "read_text",
    "reason",
    "write_atomic",
]

UTF8_BOM = b"\xef\xbb\xbf"
"""The UTF-8 byte-order mark an editor may put first: allowed in every text input, and skipped."""

_REASONS = {
    errno.ENOSPC: "the disk is full (no space left on the device)",
    errno.EDQUOT: "the disk quota is exceeded",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.EISDIR: "it is a folder",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.ENOENT: "no such file or folder",
}


def reason(exc: OSError) -> str:
    """Return an operating-system error in words (``the disk is full``, ``permission denied``)."""
    if exc.errno in _REASONS:
        return _REASONS[exc.errno]
    return exc.strerror or str(exc)


def decode_text(data: bytes, name: str) -> str:
    """Decode ``data`` as UTF-8, dropping a leading byte-order mark.

    Args:
        data: The file's bytes.
        name: The file, for the message.

    Returns:
        The text.

    Raises:
        FileAccessError: A byte sequence that is not UTF-8 (its byte offset and value named).
    """
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        offset = exc.start + (len(UTF8_BOM) if data.startswith(UTF8_BOM) else 0)
        byte = data[offset : offset + 1].hex()
        raise FileAccessError(
            f"{name}: not UTF-8 text: byte 0x{byte} at byte offset {offset} ({exc.reason}); "
            "save the file as UTF-8"
        ) from None


def read_text(path: Path, name: str | None = None) -> str:
    """Read a UTF-8 text file (a byte-order mark allowed).

    Args:
        path: The file.
        name: How messages name it (default: the path as given).

    Returns:
        The text, without a byte-order mark.

    Raises:
        FileAccessError: The file cannot be read, or is not UTF-8 (file and byte offset named).
    """
    shown = str(path) if name is None else name
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise FileAccessError(f"{shown}: cannot read: {reason(exc)}") from None
    return decode_text(data, shown)


def _file_mode(path: Path) -> int:
    """Return the mode the new file gets: the replaced file's, else ``0o666`` less the umask."""
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except OSError:
        pass  # no file yet: a new one's mode
    return 0o666 & ~_umask()


def _umask() -> int:
    """Return this process's umask, read without changing it where Linux allows."""
    try:
        for line in Path("/proc/self/status").read_text(encoding="ascii").splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass  # not Linux: set and restore it (a moment's race with other threads' files)
    umask = os.umask(0o022)
    os.umask(umask)
    return umask


def _write_all(fd: int, payload: bytes) -> None:
    """Write every byte of ``payload`` to ``fd`` and sync it to the disk."""
    view = memoryview(payload)
    while view:
        written = os.write(fd, view)
        view = view[written:]
    os.fsync(fd)


def write_atomic(path: Path, data: str | bytes) -> None:
    """Replace ``path`` with ``data`` all at once: a temporary file, fsync, then a rename.

    On any failure (a full disk, a signal, a crash before the rename) the previous file is
    untouched and the temporary file is removed.

    Args:
        path: The file to write; its folder is created if needed.
        data: Text (written as UTF-8) or bytes.

    Raises:
        FileAccessError: The file cannot be written (the path and the reason named).
    """
    # A link is followed, so that its target is replaced and the link stays a link.
    path = Path(os.path.realpath(path)) if Path(path).is_symlink() else Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    if path.exists() and not path.is_file() and not path.is_dir():
        raise FileAccessError(f"cannot write {path}: it is not a regular file (a device or a pipe)")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise FileAccessError(f"cannot write {path}: {reason(exc)}") from None
    try:
        os.fchmod(fd, _file_mode(path))
        _write_all(fd, payload)
        os.close(fd)
        fd = -1
        os.replace(temporary, path)
    except BaseException as exc:
        if fd >= 0:
            os.close(fd)
        Path(temporary).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            kept = "; the previous file is kept" if path.is_file() else ""
            raise FileAccessError(f"cannot write {path}: {reason(exc)}{kept}") from None
        raise


def _nearest_existing(path: Path) -> Path:
    """Return ``path`` or its nearest ancestor that exists (the current folder at worst)."""
    for candidate in (path, *path.parents):
        try:
            if candidate.exists():
                return candidate
        except OSError:
            continue
    return Path.cwd()


def _check_writable_folder(folder: Path, option: str, path: Path) -> None:
    """Refuse ``path`` unless its nearest existing ancestor is a folder this process can write."""
    existing = _nearest_existing(folder)
    if not existing.is_dir():
        raise FileAccessError(f"{option} {path}: {existing} is a file, not a folder")
    try:
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as exc:
        message = f"{option} {path}: cannot write into {existing}: {reason(exc)}"
        raise FileAccessError(message) from None


def check_output_file(path: Path, option: str = "--out") -> None:
    """Refuse, before any work, a file path that cannot be written.

    Args:
        path: Where a file will be written.
        option: The option that gave it, for the message (``--out``, ``--trace``).

    Raises:
        FileAccessError: ``path`` is a folder, lies under a file, or its folder cannot be written.
    """
    path = Path(path)
    if path.is_dir():
        raise FileAccessError(f"{option} {path}: is a folder; expected a file name")
    if path.exists() and not path.is_file():
        raise FileAccessError(f"{option} {path}: is not a regular file (a device or a pipe)")
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    _check_writable_folder(target.parent, option, path)


def check_output_folder(path: Path, option: str = "--out") -> None:
    """Refuse, before any work, a folder path that cannot be created or written into.

    Args:
        path: A folder that will be created (if missing) and written into.
        option: The option that gave it, for the message.

    Raises:
        FileAccessError: ``path`` is a file, lies under a file, or cannot be written.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise FileAccessError(f"{option} {path}: is a file; expected a folder")
    _check_writable_folder(path, option, path)
