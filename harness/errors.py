"""Error types the CLI turns into exit code 2 with a one-paragraph message."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class HarnessError(Exception):
    """A user-facing error: bad input, a missing file, a mismatched checkpoint. Exit code 2."""


class ScenarioError(HarnessError, ValueError):
    """A scenario file that cannot be used: it names the file, the field path and the fix."""


def did_you_mean(word: str, allowed: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest allowed word, or an empty string."""
    match = difflib.get_close_matches(str(word), [str(a) for a in allowed], n=1, cutoff=0.6)
    return f" (did you mean '{match[0]}'?)" if match else ""


def unknown(kind: str, word: str, allowed: Iterable[str]) -> str:
    """The standard message for an unknown name: what was found, a suggestion, what is allowed."""
    allowed = sorted(str(a) for a in allowed)
    return f"unknown {kind} '{word}'{did_you_mean(word, allowed)}; allowed: {', '.join(allowed)}"
