"""Where a name stands in a PDDL file: ``line:col`` for parse and validation errors."""

from __future__ import annotations

import re


def locate(text: str, token: str, after: str | None = None) -> str:
    r"""Return ``line:col`` of the first whole-word occurrence of ``token``, else ``""``.

    Args:
        text: The file's text.
        token: A name (predicate, type, object) or an atom's text such as ``(at a b)``;
            whitespace inside it matches any whitespace. Comments are skipped.
        after: A regular expression for where to start looking, e.g. ``\(:action\s+flip``;
            the whole file is searched when it is absent or not found.

    """
    code = re.sub(r";[^\n]*", lambda m: " " * len(m.group()), text)
    start = 0
    if after:
        anchor = re.search(after, code, re.IGNORECASE)
        start = anchor.start() if anchor else 0
    body = r"\s+".join(re.escape(part) for part in token.split())
    pattern = re.compile(r"(?<![\w\-?])" + body + r"(?![\w\-])", re.IGNORECASE)
    match = pattern.search(code, start) or pattern.search(code)
    if not match:
        return ""
    line = code.count("\n", 0, match.start()) + 1
    column = match.start() - (code.rfind("\n", 0, match.start()) + 1) + 1
    return f"{line}:{column}"
