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


def _state_tol_line(br) -> str | None:
    """The line saying where a branch (with its sub- and detached branches) misses its state tolerance, or
    None where it meets it (or had none). Not a failure: the response is complete (success is coverage), the
    points flagged are reported (state_tol_met 0 in branch.csv) with their state error."""
    if br.state_tol_met is not False:
        return None
    bad = sorted((p for b in br.all_branches() for p in b.points if p.state_tol_met is False), key=lambda p: p.omega)
    tol = br.stats.get("state_tol", {}).get("tol", br.solver.get("state_tol"))
    where = ", ".join(f"{p.omega:.6g} ({p.state_error:.4g}, R = {p.harmonics})" for p in bad[:4])
    return (f"state tolerance {tol:g} NOT met at {_n(len(bad), 'point')} (omega (state error, R): {where}"
            f"{', ...' if len(bad) > 4 else ''}): flagged state_tol_met = 0 in branch.csv; the response is "
            "complete, these points are less accurate than asked")

