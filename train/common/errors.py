"""How the commands name an exception in one line."""

from __future__ import annotations

__all__ = ["one_line"]


def one_line(exc: BaseException) -> str:
    """Return ``"TypeName: first line of the message"`` (or the type alone when it has none).

    Parameters
    ----------
    exc : BaseException
        The exception.

    Returns
    -------
    str
        One line, for a status message or a record.
    """
    text = str(exc).strip()
    first = text.splitlines()[0] if text else ""
    return f"{type(exc).__name__}: {first}" if first else type(exc).__name__
