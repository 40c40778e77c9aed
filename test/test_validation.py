import pytest

from blockroots_ros.core.validation import check_choice


@pytest.mark.parametrize('choices, listed', [
    (('clip',), "'clip'"),
    (('clip', 'scale'), "'clip' or 'scale'"),
    (('robust', 'balanced', 'gain'), "'robust', 'balanced' or 'gain'"),
])
def test_check_choice_names_the_argument_and_every_choice(choices, listed):
    assert check_choice('saturation', choices[-1], choices) == choices[-1]
    with pytest.raises(ValueError, match=f"^saturation must be {listed}, got 'wrap'$"):
        check_choice('saturation', 'wrap', choices)


def test_check_choice_refuses_what_is_not_a_string():
    with pytest.raises(ValueError, match=r"^method must be 'rml' or 'rels', got None$"):
        check_choice('method', None, ('rml', 'rels'))
