import dataclasses
import math

import pytest

import irs_gym
from irs_gym import catalogue
from irs_gym.catalogue import get_vehicle, list_vehicles
from irs_gym.validation import ParameterError
from irs_gym.vehicles import Body, Chassis, SteerActuator, Vehicle

G = 9.81
# Unit conversions of the DOT figures CommonRoad converts (exact definitions).
SLUG = 4.4482216152605 / 0.3048  # [kg] = lbf s^2 / ft
SLUG_FT2 = SLUG * 0.3048**2  # [kg m^2] = lbf ft s^2
FT = 0.3048  # [m]

CHASSIS_ONLY = (
    "commonroad_ford_escort",
    "commonroad_bmw_320i",
    "commonroad_vw_vanagon",
    "f1tenth",
    "rajamani_sedan",
)

VALID_CHASSIS = {
    "mass": 4.0,
    "yaw_inertia": 0.073,
    "cg_to_front": 0.115,
    "cg_to_rear": 0.155,
    "cornering_stiffness_front": 45.0,
    "cornering_stiffness_rear": 60.0,
    "friction_coefficient": 1.0,
}
VALID_ACTUATOR = {
    "gain": 0.35,
    "natural_frequency": 50.0,
    "damping": 0.7,
    "rate_limit": 6.0,
    "command_limit": 1.0,
}
VALID_BODY = {"length": 0.4, "width": 0.19}
BAD_NUMBERS = [math.nan, math.inf, -math.inf, -1.0, 0.0, True, False, None, [1.0]]


def make_vehicle(**changes):
    fields = {
        "name": "test",
        "chassis": Chassis(**VALID_CHASSIS),
        "front_steer": SteerActuator(**VALID_ACTUATOR),
        "rear_steer": SteerActuator(**VALID_ACTUATOR),
        "delay": 0.015,
        "design_speed": 3.0,
        "body": Body(**VALID_BODY),
        "source": "test",
    }
    fields.update(changes)
    return Vehicle(**fields)


# ---------------------------------------------------------------- the catalogue


def test_irs2_is_exactly_the_design_document_set():
    v = get_vehicle("irs2")
    c = v.chassis
    assert (c.mass, c.yaw_inertia, c.cg_to_front, c.cg_to_rear) == (4.0, 0.0730, 0.115, 0.155)
    assert (c.cornering_stiffness_front, c.cornering_stiffness_rear) == (45.0, 60.0)
    assert c.wheelbase == pytest.approx(0.270)
    f, r = v.front_steer, v.rear_steer
    assert (f.gain, f.natural_frequency, f.damping) == (0.35, 2 * math.pi * 8, 0.7)
    assert (r.gain, r.natural_frequency, r.damping) == (0.30, 2 * math.pi * 6, 0.8)
    assert f.rate_limit == r.rate_limit == 6.0
    assert f.command_limit == r.command_limit == 1.0
    assert v.delay == 0.015
    assert v.design_speed == 3.0
    assert "assumption" in v.source


def test_irs1_is_a_front_steer_only_irs_car():
    v = get_vehicle("irs1")
    assert v.rear_steer is None
    assert not v.has_rear_steer
    assert v.front_steer is not None
    assert v.delay == 0.015
    v.require_actuators(rear=False)
    with pytest.raises(ParameterError, match="front-steer only"):
        v.require_actuators(rear=True)
    assert "assumption" in v.source


def test_irs3_is_a_heavier_four_wheel_steer_car():
    v3, v2 = get_vehicle("irs3"), get_vehicle("irs2")
    assert v3.has_rear_steer
    assert v3.front_steer is not None
    assert v3.chassis.mass > v2.chassis.mass
    assert v3.chassis.yaw_inertia > v2.chassis.yaw_inertia
    v3.require_actuators(rear=True)
    assert "independent drive motors" in v3.source
    assert "assumption" in v3.source


@pytest.mark.parametrize("name", ["irs1", "irs2", "irs3"])
def test_irs_cars_understeer_and_are_stable_at_their_design_speed(name):
    v = get_vehicle(name)
    assert v.chassis.understeer_gradient > 0
    assert irs_gym.BicycleModel(v, v.design_speed).is_stable


@pytest.mark.parametrize(
    ("name", "car", "mass_slug", "iz_slug_ft2", "a_ft", "b_ft", "length", "width"),
    [
        ("commonroad_ford_escort", "Ford Escort", 84.0, 1135.0, 2.9, 4.95, 4.298, 1.674),
        (
            "commonroad_bmw_320i",
            "BMW 320i",
            74.91452,
            1321.416,
            3.793293,
            4.667707,
            4.508,
            1.610,
        ),
        (
            "commonroad_vw_vanagon",
            "VW Vanagon",
            101.3367,
            1824.078,
            3.775563,
            4.334437,
            4.569,
            1.844,
        ),
    ],
)
def test_commonroad_entries_equal_the_source_dot_figures_in_si(
    name, car, mass_slug, iz_slug_ft2, a_ft, b_ft, length, width
):
    # The catalogue stores CommonRoad's SI values; the source's DOT figures in
    # imperial units, converted here, must give them back.
    v = get_vehicle(name)
    c = v.chassis
    assert c.mass == pytest.approx(mass_slug * SLUG, rel=1e-6)
    assert c.yaw_inertia == pytest.approx(iz_slug_ft2 * SLUG_FT2, rel=1e-6)
    assert c.cg_to_front == pytest.approx(a_ft * FT, rel=1e-6)
    assert c.cg_to_rear == pytest.approx(b_ft * FT, rel=1e-6)
    assert (v.body.length, v.body.width) == (length, width)
    assert car in v.source
    assert "parameters_vehicle" in v.source


@pytest.mark.parametrize(
    "name", ["commonroad_ford_escort", "commonroad_bmw_320i", "commonroad_vw_vanagon"]
)
def test_commonroad_cornering_stiffness_is_mu_cs_times_static_axle_load(name):
    c = get_vehicle(name).chassis
    L = c.cg_to_front + c.cg_to_rear
    fz_front = c.mass * G * c.cg_to_rear / L
    fz_rear = c.mass * G * c.cg_to_front / L
    assert fz_front + fz_rear == pytest.approx(c.mass * G)
    # mu * C_S = p_dy1 * (-p_ky1 / p_dy1) = -p_ky1 = 21.92 1/rad.
    assert c.cornering_stiffness_front == pytest.approx(21.92 * fz_front, rel=1e-4)
    assert c.cornering_stiffness_rear == pytest.approx(21.92 * fz_rear, rel=1e-4)
    assert c.friction_coefficient == 1.0489
    # Load-proportional tires with one coefficient: a neutral-steer car.
    assert c.understeer_gradient == 0.0
    model = irs_gym.BicycleModel(c, 25.0)
    assert math.isnan(model.critical_speed)
    assert math.isnan(model.characteristic_speed)


def test_f1tenth_entry_is_the_f110_gym_default_car():
    v = get_vehicle("f1tenth")
    c = v.chassis
    assert (c.mass, c.yaw_inertia, c.cg_to_front, c.cg_to_rear) == (3.74, 0.04712, 0.15875, 0.17145)
    L = 0.15875 + 0.17145
    assert c.cornering_stiffness_front == pytest.approx(1.0489 * 4.718 * 3.74 * G * 0.17145 / L)
    assert c.cornering_stiffness_rear == pytest.approx(1.0489 * 5.4562 * 3.74 * G * 0.15875 / L)
    assert c.friction_coefficient == 1.0489
    assert (v.body.length, v.body.width) == (0.58, 0.31)
    assert "3.2 rad/s" in v.source
    assert c.understeer_gradient > 0  # C_Sr > C_Sf


def test_rajamani_entry_doubles_the_per_tire_stiffness():
    v = get_vehicle("rajamani_sedan")
    c = v.chassis
    assert (c.mass, c.yaw_inertia, c.cg_to_front, c.cg_to_rear) == (1573.0, 2873.0, 1.1, 1.58)
    assert c.cornering_stiffness_front == c.cornering_stiffness_rear == 160000.0
    assert "not verified" in v.source
    assert "assumption" in v.source  # the body size is not in the book


@pytest.mark.parametrize("name", CHASSIS_ONLY)
def test_public_source_entries_are_chassis_only(name):
    v = get_vehicle(name)
    assert v.front_steer is None
    assert v.rear_steer is None
    assert v.delay == 0.0
    assert v.design_speed > 0
    assert irs_gym.BicycleModel(v, v.design_speed).is_stable
    with pytest.raises(ParameterError, match="chassis-only"):
        v.require_actuators(rear=False)
    with pytest.raises(ParameterError, match="chassis-only"):
        irs_gym.plant_transfer_function(v, v.design_speed, "front")


def test_every_catalogue_entry_names_its_source():
    names = list_vehicles()
    assert names == sorted(names)
    assert {"irs1", "irs2", "irs3", *CHASSIS_ONLY} <= set(names)
    for name in names:
        v = get_vehicle(name)
        assert v.name == name
        assert len(v.source) > 40


def test_get_vehicle_is_exported_at_the_top_level():
    assert irs_gym.get_vehicle("irs2") is get_vehicle("irs2")


@pytest.mark.parametrize("bad", ["irs9", "", None, 2, ["irs2"]])
def test_unknown_vehicle_name_lists_the_known_ones(bad):
    with pytest.raises(ValueError, match="known vehicles") as err:
        get_vehicle(bad)
    for name in list_vehicles():
        assert repr(name) in str(err.value)


def test_register_vehicle_adds_and_refuses_duplicates(monkeypatch):
    monkeypatch.setattr(catalogue, "_CATALOGUE", dict(catalogue._CATALOGUE))
    car = make_vehicle(name="my_car")
    catalogue.register_vehicle(car)
    assert get_vehicle("my_car") is car
    with pytest.raises(ParameterError, match="already"):
        catalogue.register_vehicle(make_vehicle(name="my_car"))
    catalogue.register_vehicle(make_vehicle(name="my_car", delay=0.0), overwrite=True)
    assert get_vehicle("my_car").delay == 0.0
    with pytest.raises(ParameterError, match="must be a Vehicle"):
        catalogue.register_vehicle("irs2")


# ----------------------------------------------------------- derived quantities


def test_static_axle_loads_add_up_to_the_weight():
    c = get_vehicle("irs2").chassis
    assert c.normal_load_front + c.normal_load_rear == pytest.approx(c.mass * G)
    assert c.normal_load_front * c.cg_to_front == pytest.approx(c.normal_load_rear * c.cg_to_rear)


def test_understeer_gradient_sign_follows_the_axle_balance():
    under = Chassis(**VALID_CHASSIS)
    over = dataclasses.replace(under, cornering_stiffness_front=80.0, cornering_stiffness_rear=30.0)
    assert under.understeer_gradient > 0
    assert over.understeer_gradient < 0


def test_scaled_multiplies_fields_and_rejects_unknown_ones():
    c = get_vehicle("irs2").chassis
    s = c.scaled(mass=1.1, yaw_inertia=0.5)
    assert s.mass == pytest.approx(4.4)
    assert s.yaw_inertia == pytest.approx(0.0365)
    assert s.cg_to_front == c.cg_to_front
    with pytest.raises(ParameterError, match="no field 'mas'"):
        c.scaled(mas=1.1)
    with pytest.raises(ParameterError, match=r"scaled\(mass=...\)"):
        c.scaled(mass=-1.0)
    a = get_vehicle("irs2").front_steer.scaled(natural_frequency=0.5)
    assert a.natural_frequency == pytest.approx(math.pi * 8)


def test_dataclasses_are_frozen():
    v = get_vehicle("irs2")
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.delay = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.chassis.mass = 1.0


def test_with_actuators_and_replace_return_validated_copies():
    v = get_vehicle("rajamani_sedan")
    servo = SteerActuator(**VALID_ACTUATOR)
    w = v.with_actuators(servo, None, delay=0.02)
    assert w.front_steer is servo
    assert w.delay == 0.02
    assert v.front_steer is None
    with pytest.raises(ParameterError, match=r"Vehicle\.delay"):
        v.replace(delay=-1.0)


# ------------------------------------------------------------------- validation


@pytest.mark.parametrize("field", sorted(VALID_CHASSIS))
@pytest.mark.parametrize("bad", BAD_NUMBERS, ids=repr)
def test_bad_chassis_field_raises_naming_it(field, bad):
    with pytest.raises(ValueError, match=rf"Chassis\.{field}") as err:
        Chassis(**{**VALID_CHASSIS, field: bad})
    assert isinstance(err.value, ParameterError)


@pytest.mark.parametrize(
    ("field", "bad"),
    [
        (field, bad)
        for field in sorted(VALID_ACTUATOR)
        for bad in BAD_NUMBERS
        if not (field == "rate_limit" and bad == math.inf)  # inf means "no limit"
    ],
    ids=repr,
)
def test_bad_actuator_field_raises_naming_it(field, bad):
    with pytest.raises(ValueError, match=rf"SteerActuator\.{field}"):
        SteerActuator(**{**VALID_ACTUATOR, field: bad})


def test_actuator_damping_above_range_and_infinite_rate_limit():
    with pytest.raises(ValueError, match=r"SteerActuator\.damping must be in \(0, 10\]"):
        SteerActuator(**{**VALID_ACTUATOR, "damping": 11.0})
    assert SteerActuator(**{**VALID_ACTUATOR, "rate_limit": math.inf}).rate_limit == math.inf


@pytest.mark.parametrize("field", sorted(VALID_BODY))
@pytest.mark.parametrize("bad", BAD_NUMBERS, ids=repr)
def test_bad_body_field_raises_naming_it(field, bad):
    with pytest.raises(ValueError, match=rf"Body\.{field}"):
        Body(**{**VALID_BODY, field: bad})


def test_error_message_gives_the_value_and_the_allowed_range():
    with pytest.raises(ValueError, match=r"Chassis\.mass must be a finite number > 0 \[kg\], got"):
        Chassis(**{**VALID_CHASSIS, "mass": -2.0})


@pytest.mark.parametrize(
    ("field", "bad"),
    [
        ("name", ""),
        ("name", 3),
        ("name", None),
        ("chassis", None),
        ("chassis", VALID_CHASSIS),
        ("front_steer", VALID_ACTUATOR),
        ("front_steer", "servo"),
        ("rear_steer", 1.0),
        ("delay", math.nan),
        ("delay", math.inf),
        ("delay", -0.001),
        ("delay", True),
        ("delay", None),
        ("design_speed", 0.0),
        ("design_speed", -3.0),
        ("design_speed", math.nan),
        ("design_speed", math.inf),
        ("design_speed", False),
        ("body", (0.4, 0.19)),
        ("body", None),
        ("source", None),
        ("source", 1),
    ],
)
def test_bad_vehicle_field_raises_naming_it(field, bad):
    with pytest.raises(ValueError, match=rf"Vehicle\.{field}"):
        make_vehicle(**{field: bad})


def test_valid_vehicle_accepts_zero_delay_and_missing_actuators():
    v = make_vehicle(delay=0.0, front_steer=None, rear_steer=None)
    assert v.delay == 0.0
    assert not v.has_rear_steer


def test_replace_names_an_unknown_field() -> None:
    with pytest.raises(ParameterError, match=r"Vehicle has no field 'bogus'; fields: \['body'"):
        irs_gym.get_vehicle("irs2").replace(bogus=1)
