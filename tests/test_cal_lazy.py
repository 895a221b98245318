"""if()/select() evaluate only the chosen branch where it matters, as calcomp does lazily:
a branch asking for a real argument the primitive lacks is an error only where it is chosen."""

from __future__ import annotations

import numpy as np
import pytest

from pyrad.cal import CalContext
from pyrad.errors import SceneError

CAL = """
pick = select(arg(1), arg(2), arg(2) + arg(5), Dx * arg(3));
sun = arg(4) * Dx + arg(5);
cond = if(Dx - .5, sun, arg(2));
"""


def _value(name, dx, args):
    ctx = CalContext(rayinit=False)
    ctx.load_text(CAL, filename="lazy.cal")
    return np.broadcast_to(ctx.value(name, {"Dx": dx, "args": args}), np.shape(dx))


def test_untaken_branch_may_ask_for_missing_argument():
    dx = np.linspace(-1, 1, 7)
    assert np.array_equal(_value("pick", dx, (1.0, 3.0, 2.0)), np.full(7, 3.0))
    assert np.array_equal(_value("pick", dx, (3.0, 3.0, 2.0)), 2.0 * dx)
    # only elements with Dx <= .5 exist, all take the else branch
    assert np.array_equal(_value("cond", dx[dx <= .5], (1.0, 4.0)), np.full(5, 4.0))


def test_taken_branch_with_missing_argument_is_an_error_naming_it():
    with pytest.raises(SceneError, match="missing real argument 5"):
        _value("pick", np.linspace(-1, 1, 7), (2.0, 3.0, 2.0))
    # per element: one element chooses the branch that needs arg(4) and arg(5)
    with pytest.raises(SceneError, match="missing real argument [45]"):
        _value("cond", np.array([0.0, 0.2, 0.9]), (1.0, 4.0))


def test_mixed_choice_per_element_matches_eager_values_when_all_arguments_exist():
    dx = np.linspace(-1, 1, 11)
    args = (1.0, 4.0, 2.0, 3.0, 5.0)
    assert np.allclose(_value("cond", dx, args), np.where(dx > .5, 3.0 * dx + 5.0, 4.0))
    choice = np.array([1.0, 2.0, 3.0] * 3 + [0.0, 9.0])
    ctx = CalContext(rayinit=False)
    ctx.load_text("v = select(Dy, arg(1), arg(2) + Dx, Dx * arg(3));", filename="m.cal")
    got = ctx.value("v", {"Dx": dx, "Dy": choice, "args": (7.0, 1.0, 2.0)})
    expected = np.select([choice == 0, choice == 1, choice == 2, choice == 3],
                         [3.0, 7.0, 1.0 + dx, 2.0 * dx], default=0.0)
    assert np.array_equal(got, expected)
