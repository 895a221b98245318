"""A small built-in bitmap font (5x7 glyphs in a 6x8 cell) for the legends pyrad draws, so
labels need no font library. Each glyph is seven rows, top first, of five bits (16 = the
leftmost column), written as two hex digits a row."""

from __future__ import annotations

import numpy as np

_GLYPHS = {
    " ": "00000000000000", "0": "0e11131519110e", "1": "040c040404040e",
    "2": "0e11010204081f", "3": "1f02040201110e", "4": "02060a121f0202",
    "5": "1f101e0101110e", "6": "0608101e11110e", "7": "1f010204080808",
    "8": "0e11110e11110e", "9": "0e11110f01020c", ".": "00000000000c0c",
    "-": "0000001f000000", "+": "0004041f040400", "/": "00010204081000",
    "%": "18190204081303", "(": "02040808080402", ")": "08040202020408",
    ":": "000c0c000c0c00", ",": "000000000c0408", "=": "00001f001f0000",
    "^": "040a1100000000", "_": "0000000000001f", "*": "0004150e150400",
    "\u00b2": "0c02040e000000",
    "a": "00000e010f110f", "b": "10101619111e1e", "c": "00000e1010110e",
    "d": "01010d1311110f", "e": "00000e111f100e", "f": "0609081c080808",
    "g": "000f11110f010e", "h": "10101619111111", "i": "04000c0404040e",
    "j": "0200060202120c", "k": "10101214181412",
    "l": "0c04040404040e", "m": "00001a15151111", "n": "00001619111111",
    "o": "00000e1111110e", "p": "00001e111e1010", "q": "00000d130f0101",
    "r": "00001619101010", "s": "00000e100e011e", "t": "08081c08080906",
    "u": "0000111111130d", "v": "00001111110a04",
    "w": "0000111115150a", "x": "0000110a040a11", "y": "000011110f010e",
    "z": "00001f0204081f",
    "A": "0e1111111f1111", "B": "1e11111e11111e", "C": "0e11101010110e",
    "D": "1c12111111121c", "E": "1f10101e10101f", "F": "1f10101e101010",
    "G": "0e11101711110f", "H": "1111111f111111", "I": "0e04040404040e",
    "J": "0702020202120c", "K": "11121418141211", "L": "1010101010101f",
    "M": "111b1515111111", "N": "11111915131111", "O": "0e11111111110e",
    "P": "1e11111e101010", "Q": "0e11111115120d", "R": "1e11111e141211",
    "S": "0f10100e01011e", "T": "1f040404040404", "U": "1111111111110e",
    "V": "11111111110a04", "W": "1111111515150a", "X": "11110a040a1111",
    "Y": "1111110a040404", "Z": "1f01020408101f",
}
_UNKNOWN = "1f11111111111f"
CELL_WIDTH, CELL_HEIGHT = 6, 8


def _glyph(char: str) -> np.ndarray:
    code = _GLYPHS.get(char, _UNKNOWN)
    rows = [int(code[k:k + 2], 16) for k in range(0, 14, 2)]
    cell = np.zeros((CELL_HEIGHT, CELL_WIDTH), dtype=bool)
    for r, bits in enumerate(rows):
        for c in range(5):
            cell[r, c] = bool(bits & (16 >> c))
    return cell


def text_mask(text: str, height: int) -> np.ndarray:
    """A (height, width) boolean mask of ``text``: glyphs scaled by the largest whole factor
    that fits ``height`` (at least 1), centred vertically."""
    scale = max(1, height // CELL_HEIGHT)
    cells = [_glyph(c) for c in text] or [np.zeros((CELL_HEIGHT, 0), dtype=bool)]
    line = np.concatenate(cells, axis=1)
    line = np.repeat(np.repeat(line, scale, axis=0), scale, axis=1)
    mask = np.zeros((max(height, line.shape[0]), line.shape[1]), dtype=bool)
    top = (mask.shape[0] - line.shape[0]) // 2
    mask[top:top + line.shape[0]] = line
    return mask
