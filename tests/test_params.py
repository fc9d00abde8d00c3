"""`--set` parsing: property-based (hypothesis) round trips and refusals."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tisph.base.errors import UserError, cli_message
from tisph.base.params import Param, parse_assignments, resolve
from tisph.cases.bfs.scene import BackwardFacingStep

RE = Param(100.0, "Reynolds number", min=0.0, min_exclusive=True)
RES = Param(20, "resolution", "int", min=4, max=2000)
SW = Param(True, "switch", "onoff")
CH = Param("a", "choice", "choice", ("a", "b", "none"))


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=1e-300, max_value=1e300, allow_nan=False, allow_infinity=False))
def test_positive_floats_round_trip(x):
    assert RE.parse("re", repr(x)) == x


@settings(max_examples=100, deadline=None)
@given(st.floats(max_value=0.0, allow_nan=False, allow_infinity=False))
def test_non_positive_refused(x):
    with pytest.raises(UserError, match="must be >"):
        RE.parse("re", repr(x))


@settings(max_examples=100, deadline=None)
@given(st.integers())
def test_int_range(n):
    if 4 <= n <= 2000:
        assert RES.parse("resolution", str(n)) == n
    else:
        with pytest.raises(UserError):
            RES.parse("resolution", str(n))


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=12))
def test_garbage_is_refused_or_parsed_never_crashes(text):
    for p in (RE, RES, SW, CH):
        try:
            v = p.parse("x", text)
        except UserError as exc:
            assert str(exc).startswith("params['x'] = ")
            assert cli_message(exc).startswith("--set x=")
        else:
            if p is RE:
                assert math.isfinite(v) and v > 0


def test_onoff_and_choice_words():
    assert SW.parse("s", "off") is False and SW.parse("s", "ON") is True
    assert CH.parse("c", "off") == "none"  # "off" means the "none" choice
    with pytest.raises(UserError, match="choose one of"):
        CH.parse("c", "z")


def test_assignments_and_unknown_names():
    assert parse_assignments(["re=5", "wall-function=off"]) == {"re": "5",
                                                                 "wall_function": "off"}
    with pytest.raises(UserError, match="did you mean closure"):
        resolve(BackwardFacingStep.all_parameters(), {"closur": "sps"}, "bfs")
    with pytest.raises(UserError, match="expected name=value"):
        parse_assignments(["re"])


def test_python_and_command_line_spell_the_setting_their_own_way():
    """A parameter refused through ``tisph.run(params=...)`` is named as Python passes it
    (``params['re'] = -1.0``), and on the command line as ``--set re=-1.0``: the same
    refusal, each in the spelling its user typed."""
    with pytest.raises(UserError) as info:
        RE.parse("re", -1.0)
    assert str(info.value).startswith("params['re'] = -1.0: must be >")
    assert cli_message(info.value).startswith("--set re=-1.0: must be >")
