"""Checking a user's choice of names (models, fitted parameters) against the allowed ones."""

from __future__ import annotations

from collections.abc import Collection, Iterable


def checked_choices(names: Iterable[str], allowed: Collection[str], *, what: str,
                    unknown: str | None = None) -> tuple[str, ...]:
    """The chosen names as a tuple, each allowed and none repeated.

    Parameters
    ----------
    names : iterable of str
        The user's choice, in its order.
    allowed : collection of str
        The names there are, in the order an error message lists them.
    what : str
        What a name is, singular (``"model"``, ``"fit parameter"``), for the messages.
    unknown : str, optional
        The words before an unknown name (default ``"unknown <what>"``).

    Raises
    ------
    ValueError
        No name, an unknown one or a repeated one; the message lists the allowed names.
    """
    names = tuple(names)
    choose = f"choose from {', '.join(allowed)}"
    if not names:
        raise ValueError(f"no {what} chosen; {choose}")
    bad = [n for n in names if n not in allowed]
    if bad:
        raise ValueError(f"{unknown or 'unknown ' + what} {', '.join(bad)}; {choose}")
    if len(set(names)) != len(names):
        raise ValueError(f"{what}s repeated: {', '.join(names)}")
    return names
