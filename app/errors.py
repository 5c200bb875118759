"""Errors meant for people: printed as one line, never as a traceback."""

from __future__ import annotations

import difflib
import unicodedata
from collections.abc import Iterable

from sim.world import BIDI_CONTROLS


class UserError(Exception):
    """Bad input from a user: a wrong argument, a broken file. The message names the problem."""


def first_line(error: BaseException) -> str:
    """The first line of ``error``'s message (its type's name when there is none): what a
    person sees of an error in one line (CLI messages, the web panel)."""
    return (str(error).splitlines() or [""])[0] or type(error).__name__


def is_control(char: str) -> bool:
    """A C0 or C1 control character (a NUL, an escape, a carriage return, a newline)."""
    return unicodedata.category(char) == "Cc"


def printable(text: str) -> str:
    """``text`` with control characters but the newline (a file name's escape sequence, a
    carriage return) and bidirectional overrides (:data:`sim.world.BIDI_CONTROLS`) written as
    escapes: a hostile name cannot rewrite the terminal."""
    return "".join(
        (f"\\u{ord(c):04x}" if ord(c) > 0xff else f"\\x{ord(c):02x}")
        if (is_control(c) and c != "\n") or c in BIDI_CONTROLS else c
        for c in text)


def did_you_mean(value: str, known: Iterable[str]) -> str:
    """`` (did you mean 'office'?)`` for the closest of ``known``, or "" if none is close."""
    close = difflib.get_close_matches(value, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""
