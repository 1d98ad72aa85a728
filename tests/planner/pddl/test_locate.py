"""Tests of planner.pddl.locate: line:col of a token, comments skipped, the after anchor."""

from __future__ import annotations

import pytest

from toolsmith.planner.pddl.locate import locate

TEXT = """\
(define (domain d)
  ; (at ?x ?y) in a comment, and on-table too
  (:predicates (at ?x ?y) (on-table ?x) (on ?x ?y))
  (:action flip
    :precondition (AT ?x   ?y)
    :effect (on ?x ?y)))
"""


def test_locate_skips_comments_and_matches_whole_words() -> None:
    text = "; (clear a) in a comment\n(clear ab)\n  (clear   a)\n"
    assert locate(text, "(clear a)") == "3:3"
    assert locate(text, "ab") == "2:8"
    assert locate(text, "nothing") == ""


@pytest.mark.parametrize(
    ("token", "expected"),
    [
        ("(at ?x ?y)", "3:16"),  # the comment's occurrence on line 2 is skipped
        ("on-table", "3:28"),
        ("on", "3:42"),  # not the "on" inside "on-table" nor in the comment
        ("?y", "3:23"),
        ("flip", "4:12"),
        ("d", "1:17"),
    ],
)
def test_the_first_whole_word_outside_comments_is_found(token: str, expected: str) -> None:
    assert locate(TEXT, token) == expected


def test_case_and_inner_whitespace_do_not_matter() -> None:
    assert locate(TEXT, "(at ?x ?y)", after=r"\(:action\s+flip") == "5:19"
    assert locate(TEXT, "(on   ?x\n?y)") == "3:41"


def test_after_starts_the_search_at_the_anchor() -> None:
    assert locate(TEXT, "on", after=r":effect") == "6:14"
    assert locate(TEXT, "?x", after=r"\(:ACTION\s+flip") == "5:23"


def test_a_missing_anchor_or_a_token_only_before_it_searches_the_whole_file() -> None:
    assert locate(TEXT, "on", after=r"\(:action\s+nowhere") == "3:42"
    assert locate(TEXT, "on-table", after=r":effect") == "3:28"
    assert locate(TEXT, "on-table", after=None) == "3:28"


def test_a_token_that_is_only_in_a_comment_is_not_found() -> None:
    assert locate("; (p a)\n(q a)\n", "(p a)") == ""
    assert locate("", "x") == ""
