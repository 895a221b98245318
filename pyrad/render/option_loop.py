"""The option loop of Radiance's renderers (rpmain.c, rtmain.c, rvmain.c), shared by rpict,
rtrace and rview.

Options run until the first word that does not start with '-' (or is '-' alone): that word
begins the scene argument. Each renderer applies its own options; this loop owns what they
share: the stopping rule, the refusal of '$EVAR' words and of -features.
"""

from __future__ import annotations

from typing import Callable

from pyrad.errors import UsageError

ApplyOption = Callable[[list[str], int], int]   # (words, i) -> how many words the option took


def read_options(words: list[str], apply: ApplyOption,
                 done: Callable[[], bool] = lambda: False) -> int:
    """Apply the options at the start of ``words``; return the index of the first word after
    them. ``done()``, asked after each option, ends the loop early (-defaults, -version)."""
    i = 0
    while i < len(words):
        word = words[i]
        reject_environment_options(word)
        if not word.startswith("-") or word == "-":
            break
        if word == "-features":
            raise UsageError("-features (listing the renderer's features) is not supported")
        i += apply(words, i)
        if done():
            break
    return i


def reject_environment_options(word: str) -> None:
    """Radiance's renderers expand a '$EVAR' argument into the words of that environment
    variable; pyrad does not, and must not take the word for the scene file instead."""
    if word.startswith("$") and len(word) > 1:
        raise UsageError(f"{word}: options from an environment variable ($EVAR) are not "
                         "supported; let the shell expand it (write it unquoted)")


def option_value(words: list[str], i: int) -> str:
    """The word after the option at ``words[i]``, which must be there."""
    if i + 1 >= len(words):
        raise UsageError(f"option {words[i]} needs a value")
    return words[i + 1]
