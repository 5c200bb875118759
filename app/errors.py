"""Errors meant for people: printed as one line, never as a traceback."""

from __future__ import annotations


class UserError(Exception):
    """Bad input from a user: a wrong argument, a broken file. The message names the problem."""
