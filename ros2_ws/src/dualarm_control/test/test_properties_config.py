"""Properties of dualarm_control.config: what ParameterSpec.check and resolve accept, refuse.

A value in range, of an accepted length or among the choices comes back as it is; any other
is refused with ConfigError (a ValueError) whose text names the parameter, never with
another exception. The scenario files go through :func:`resolve` without ROS, so a YAML typo
reaches ``check`` with whatever type YAML made of it.
"""

import math
import re

from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

from dualarm_control.config import ConfigError, ParameterSpec, resolve

PROPERTY = settings(max_examples=80, deadline=None, derandomize=True, database=None)
# every failure of a property below is the same bug: report one, shrunk
ONE_BUG = settings(PROPERTY, report_multiple_bugs=False)

NAMES = st.text('abcdefghijklmnopqrstuvwxyz_0123456789', min_size=1, max_size=20)
FINITE = st.floats(-1e9, 1e9, allow_nan=False)
# what a YAML file or a caller can hand over instead of a number or a list of numbers
NOT_NUMBERS = (st.text(max_size=5) | st.none() | st.dictionaries(st.text(max_size=3),
                                                                 st.integers(), max_size=2))


@st.composite
def ranged_specs(draw):
    """A numeric spec with an inclusive range [low, high]."""
    low = draw(FINITE)
    high = draw(st.floats(low, 1e9, allow_nan=False))
    return ParameterSpec(draw(NAMES), low, 'a number [1]', low, high)


@st.composite
def list_specs(draw):
    """A list spec with its accepted lengths (the defaults' among them)."""
    lengths = tuple(sorted(draw(st.sets(st.integers(0, 12), min_size=1, max_size=3))))
    return ParameterSpec(draw(NAMES), [0.0] * lengths[0], 'numbers [m]', lengths=lengths)


def _refused(spec: ParameterSpec, value) -> None:
    with pytest.raises(ConfigError, match=re.escape(repr(spec.name))):
        spec.check(value)


@PROPERTY
@given(spec=ranged_specs(), fraction=st.floats(0.0, 1.0))
def test_a_number_in_range_comes_back_as_it_is(spec, fraction):
    value = min(spec.low + fraction * (spec.high - spec.low), spec.high)
    assert spec.check(value) == value
    assert spec.check([value, spec.low, spec.high]) == [value, spec.low, spec.high]


@PROPERTY
@given(spec=ranged_specs(), offset=st.floats(1e-6, 1e12), above=st.booleans())
def test_a_number_out_of_range_is_refused_naming_the_parameter(spec, offset, above):
    value = spec.high + offset * (1 + abs(spec.high)) if above \
        else spec.low - offset * (1 + abs(spec.low))
    _refused(spec, value)
    _refused(spec, [spec.low, value])           # one number of a list out of range


@PROPERTY
@given(spec=list_specs(), length=st.integers(0, 14))
def test_a_list_of_a_wrong_length_is_refused_naming_the_parameter(spec, length):
    value = [1.0] * length
    if length in spec.lengths:
        assert spec.check(value) == value
    else:
        _refused(spec, value)


@PROPERTY
@given(choices=st.lists(NAMES, min_size=1, max_size=4, unique=True), value=st.text(max_size=8),
       name=NAMES)
def test_only_the_choices_are_accepted(choices, value, name):
    spec = ParameterSpec(name, choices[0], 'a mode', choices=tuple(choices))
    if value in choices:
        assert spec.check(value) == value
    else:
        _refused(spec, value)


@PROPERTY
@given(specs=st.lists(ranged_specs(), min_size=1, max_size=4, unique_by=lambda s: s.name),
       unknown=st.sets(NAMES, min_size=1, max_size=3))
def test_resolve_gives_defaults_and_refuses_unknown_names(specs, unknown):
    assert resolve(specs, {}) == {spec.name: spec.default for spec in specs}
    unknown -= {spec.name for spec in specs}
    if unknown:
        with pytest.raises(ConfigError, match=re.escape(repr(sorted(unknown)))):
            resolve(specs, dict.fromkeys(unknown, 1.0))


@ONE_BUG
@given(spec=ranged_specs(), value=NOT_NUMBERS)
def test_a_value_that_is_not_a_number_is_refused_naming_the_parameter(spec, value):
    _refused(spec, value)


@ONE_BUG
@given(spec=ranged_specs(), in_list=st.booleans())
def test_nan_is_outside_every_range(spec, in_list):
    _refused(spec, [spec.low, math.nan] if in_list else math.nan)


@ONE_BUG
@given(spec=list_specs(), value=FINITE | st.none() | st.text(min_size=0, max_size=12))
def test_a_value_that_is_not_a_list_is_refused_naming_the_parameter(spec, value):
    _refused(spec, value)
