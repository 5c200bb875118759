"""Errors meant for people: printed as one line, never as a traceback."""

from __future__ import annotations


class UserError(Exception):
    """Bad input from a user: a wrong argument, a broken file. The message names the problem."""


def first_line(error: BaseException) -> str:
    """The first line of ``error``'s message (its type's name when there is none): what a
    person sees of an error in one line (CLI messages, the web panel)."""
    return (str(error).splitlines() or [""])[0] or type(error).__name__
