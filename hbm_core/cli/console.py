"""Messages to the user: the one-line error of bad input (UserError, exit 2), quiet-aware output."""

from __future__ import annotations

import sys


class UserError(Exception):
    """Bad input: printed as one line, exit code 2."""


def _plain(message: str) -> str:
    """The continuation's message in the words of a frequency response (its parameter p is omega)."""
    if message.startswith("reached p = "):
        return f"complete up to omega = {message[len('reached p = '):]}"
    return message.replace(" p = ", " omega = ")


def _say(args, *msg):
    if not args.quiet:
        print(*msg)


def _fail(msg: str):
    """Why a computation did not succeed (exit 1): on stderr, also with --quiet."""
    print(f"hbm-core: {msg}", file=sys.stderr)


def _n(count, noun, plural=None):
    """'1 landmark', '11 landmarks'."""
    return f"{count} {noun if count == 1 else plural or noun + 's'}"
