"""Undoing what word processors and web pages do to scene text that is copied from them.

A scene pasted from an article arrives with curly quotes around genworm's expressions, an en dash
where a minus sign was, and non-breaking spaces between words. Radiance would read those bytes as
part of the words and fail far from the cause; pyrad maps them back to the ASCII the author typed
and says so once per file, naming the first line where it happened.
"""

from __future__ import annotations

import re

from pyrad.diagnostics import warn
from pyrad.errors import format_location

# What each typographic character was before the word processor replaced it.
_REPLACEMENTS = {
    "\u201c": '"',  # “ left double quotation mark
    "\u201d": '"',  # ” right double quotation mark
    "\u201e": '"',  # „ double low-9 quotation mark
    "\u2033": '"',  # ″ double prime
    "\u2018": "'",  # ‘ left single quotation mark
    "\u2019": "'",  # ’ right single quotation mark
    "\u2032": "'",  # ′ prime
    "\u2010": "-",  # ‐ hyphen
    "\u2011": "-",  # ‑ non-breaking hyphen
    "\u2012": "-",  # ‒ figure dash
    "\u2013": "-",  # – en dash
    "\u2014": "-",  # — em dash
    "\u2212": "-",  # − minus sign
    "\u00a0": " ",  # no-break space
    "\u2007": " ",  # figure space
    "\u202f": " ",  # narrow no-break space
    "\u2009": " ",  # thin space
    "\u200b": "",   # zero-width space (invisible, but splits nothing in Radiance)
    "\ufeff": "",   # byte order mark / zero-width no-break space
}

_TABLE = str.maketrans(_REPLACEMENTS)
_FIND = re.compile("[" + "".join(_REPLACEMENTS) + "]")


def normalize_typography(text: str, filename: str | None = None) -> str:
    """Return ``text`` with typographic quotes, dashes and spaces replaced by ASCII.

    When anything was replaced, one warning names the file, the first line affected and the
    characters found."""
    first = _FIND.search(text)
    if first is None:
        return text
    line = text.count("\n", 0, first.start()) + 1
    found = sorted(set(_FIND.findall(text)))
    names = ", ".join(_describe(c) for c in found)
    warn(f"{format_location(filename, line)}replaced typographic characters copied from a "
         f"document ({names}) by their ASCII forms")
    return text.translate(_TABLE)


def _describe(char: str) -> str:
    replacement = _REPLACEMENTS[char]
    shown = char if char.isprintable() and not char.isspace() else f"U+{ord(char):04X}"
    if replacement == " ":
        return f"{shown} -> space"
    if replacement == "":
        return f"{shown} removed"
    return f"{shown} -> {replacement}"
