"""User-facing errors: one line that says what was wrong and how to fix it.

Library code raises `UserError` (or a subclass) for mistakes a user can fix: an unknown
robot, a malformed model file, an unknown Param. The `s2r` CLI prints its message on
one line and exits 1, without a traceback. Anything else is a bug and keeps its
traceback.

    raise UserError(f"unknown robot {name!r}{did_you_mean(name, known)}")
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class UserError(Exception):
    """A mistake in the user's input; the message is the whole explanation."""


def did_you_mean(name: str, names: Iterable[str], n: int = 3) -> str:
    """' (did you mean 'a', 'b'?)' for close matches of name among names, or ''."""
    close = difflib.get_close_matches(name, list(names), n=n, cutoff=0.5)
    return f" (did you mean {', '.join(map(repr, close))}?)" if close else ""


def check_keys(given: Iterable[str], valid: Iterable[str], where: str) -> None:
    """Raise UserError naming the first key of given not in valid, with close matches."""
    valid = list(valid)
    for key in given:
        if key not in valid:
            raise UserError(
                f"{where}: unknown key {key!r}{did_you_mean(key, valid)}; "
                f"valid keys: {', '.join(valid)}"
            )


def require(module: str, extra: str, feature: str) -> None:
    """Raise UserError naming the install extra if the optional `module` is not importable."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise UserError(f"{feature} needs {module!r}, which is not installed: "
                        f"pip install 'sim2real-transfer[{extra}]' (or `make install`, which installs the lock)")
