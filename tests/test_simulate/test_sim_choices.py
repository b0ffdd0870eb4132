"""The one checker of a user's comma-list choices (models, fitted parameters)."""

from __future__ import annotations

import pytest

from simulate.choices import checked_choices

ALLOWED = ("paper", "stokes", "master")


def test_an_allowed_choice_keeps_its_order() -> None:
    assert checked_choices(iter(["master", "paper"]), ALLOWED, what="model") == ("master", "paper")


@pytest.mark.parametrize(("names", "message"), [
    ((), "no model chosen; choose from paper, stokes, master"),
    (("paper", "dem", "x"), "unknown model dem, x; choose from paper, stokes, master"),
    (("paper", "paper"), "models repeated: paper, paper"),
])
def test_a_bad_choice_names_the_problem_and_the_allowed(names: tuple[str, ...], message: str) -> None:
    with pytest.raises(ValueError) as info:
        checked_choices(names, ALLOWED, what="model")
    assert str(info.value) == message


def test_the_words_before_an_unknown_name_can_be_given() -> None:
    with pytest.raises(ValueError, match="^cannot fit roughness; choose from paper"):
        checked_choices(["roughness"], ALLOWED, what="fit parameter", unknown="cannot fit")
