"""The catalogue's similitude table (the paper's Table II) and its Markdown."""

import dataclasses

import pytest

import irs_gym
from irs_gym.analysis.similitude import (
    pi_groups,
)
from irs_gym.analysis.similitude_tables import similitude_table, similitude_table_markdown
from irs_gym.validation import ParameterError


def test_similitude_table_lists_every_catalogue_car_scale_first():
    rows = similitude_table()
    assert sorted(r.name for r in rows) == irs_gym.list_vehicles()
    kinds = [r.kind for r in rows]
    assert kinds == sorted(kinds, key=lambda k: k != "scale")
    for r in rows:
        v = irs_gym.get_vehicle(r.name)
        assert r.speed == v.design_speed
        assert r.groups == pi_groups(v, v.design_speed)
        assert (r.kind == "scale") == (v.chassis.wheelbase < 1.0)
    md = similitude_table_markdown(rows)
    lines = md.strip().splitlines()
    assert len(lines) == len(rows) + 2
    assert "Cf L/(m U^2)" in lines[0]
    assert all(line.startswith("| ") for line in lines[2:])


def test_similitude_table_speed_override_and_unknown_name():
    rows = similitude_table(["irs2"], speeds={"irs2": 3.5})
    assert rows[0].speed == 3.5
    with pytest.raises(ParameterError, match="not in the table"):
        similitude_table(["irs2"], speeds={"irs1": 3.0})


def test_similitude_table_accepts_vehicle_objects():
    v = dataclasses.replace(irs_gym.get_vehicle("irs2"), name="custom")
    assert similitude_table([v])[0].name == "custom"
