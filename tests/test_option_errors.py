"""OptionError names the field it is about (``.field``), through every way of giving options."""

from __future__ import annotations

import pytest

from lineart import OptionError
from lineart.options import Options, field


@pytest.mark.parametrize(
    "values, name, message",
    [
        ({"tones": 12}, "tones", "--tones must be between 2 and 8, got 12"),
        ({"crease": "abc"}, "crease_deg", "--crease must be a number, got abc"),
        ({"--max-qi": -1}, "max_qi", "--max-qi must be 0 or more, got -1"),
        ({"contours": "wavy"}, "contours", "unknown contours 'wavy': use one of mesh, smooth"),
        ({"light_camera": "1,2"}, "light_camera", "--light-camera must be 3 finite comma-separated numbers, got '1,2'"),
    ],
)
def test_field_errors_carry_the_field_name(values, name, message):
    with pytest.raises(OptionError) as info:
        Options.from_mapping(values)
    assert str(info.value) == message and info.value.field == name
    with pytest.raises(OptionError) as info:
        Options.from_mapping(values, where="jobs.toml [[job]] 2")
    assert str(info.value) == f"jobs.toml [[job]] 2: {message}" and info.value.field == name
    with pytest.raises(OptionError) as info:
        field(name).parse(next(iter(values.values())))
    assert info.value.field == name


def test_errors_about_several_fields_name_none():
    with pytest.raises(OptionError) as info:
        Options(lines=False)
    assert getattr(info.value, "field", None) is None
    with pytest.raises(OptionError) as info:
        Options.from_mapping({"bogus": 1})
    assert getattr(info.value, "field", None) is None and "unknown option 'bogus'" in str(info.value)
