"""The vehicle catalogue: the IRS cars and full-size cars from public sources.

The catalogue holds the canonical IRS vehicle 2 (``"irs2"``), two more
IRS-like cars, and full-size cars from public sources; :func:`get_vehicle`
returns one by name, :func:`list_vehicles` lists them and
:func:`register_vehicle` adds one.

Notes
-----
The testbed paper (Brennan & Alleyne, IEEE/ASME Trans. Mechatronics, 2000)
prints its parameter tables as images, so their numbers are not available. The
IRS sets below are *representative* sets consistent with what the paper's text
states (the 0.0730 kg m^2 pendulum inertia, the 15 ms delay, the ~8 Hz servo
bandwidth, the 3.0 m/s design speed); they are not the paper's Table I.

Catalogue: ``"irs1"`` (2WD, front steer only), ``"irs2"`` (canonical 4WS),
``"irs3"`` (4WS, independent drive motors, heavier): irs-gym representative
sets. Chassis-only entries from public sources (no steer actuators, no delay):
``"commonroad_ford_escort"``, ``"commonroad_bmw_320i"``,
``"commonroad_vw_vanagon"`` (CommonRoad vehicle models 1-3), ``"f1tenth"``
(the F1TENTH gym's 1/10 car) and ``"rajamani_sedan"`` (Rajamani's textbook
example). Each entry's ``source`` says where every number comes from.
"""

from __future__ import annotations

import math

from irs_gym.validation import ParameterError
from irs_gym.vehicles import GRAVITY, Body, Chassis, SteerActuator, Vehicle

__all__ = [
    "get_vehicle",
    "list_vehicles",
    "load_proportional_cornering_stiffness",
    "register_vehicle",
]

_IRS_SOURCE = (
    "irs-gym representative set consistent with Brennan & Alleyne, 'The Illinois Roadway "
    "Simulator', IEEE/ASME Trans. Mechatronics 5(4), 2000 (whose tables are images, so these are "
    "not its Table I)."
)

_CATALOGUE: dict[str, Vehicle] = {}


def register_vehicle(vehicle: Vehicle, *, overwrite: bool = False) -> None:
    """Add a vehicle to the catalogue under ``vehicle.name``.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle to add.
    overwrite : bool, optional
        Replace an existing entry of the same name instead of raising.
    """
    if not isinstance(vehicle, Vehicle):
        raise ParameterError(f"vehicle must be a Vehicle, got {vehicle!r}")
    if vehicle.name in _CATALOGUE and not overwrite:
        raise ParameterError(f"a vehicle named {vehicle.name!r} is already in the catalogue")
    _CATALOGUE[vehicle.name] = vehicle


def list_vehicles() -> list[str]:
    """Return the names in the catalogue, sorted.

    Returns
    -------
    list of str
        Catalogue names.
    """
    return sorted(_CATALOGUE)


def get_vehicle(name: str) -> Vehicle:
    """Return the catalogue vehicle called ``name``.

    Parameters
    ----------
    name : str
        Catalogue name, e.g. ``"irs2"``.

    Returns
    -------
    Vehicle
        The (immutable) parameter set.

    Raises
    ------
    ParameterError
        If no vehicle has that name; the message lists the known names.
    """
    try:
        return _CATALOGUE[name]
    except (KeyError, TypeError):
        raise ParameterError(
            f"unknown vehicle {name!r}; known vehicles: {list_vehicles()}"
        ) from None


# The IRS front servo (irs2's, irs-gym's canonical values). The paper:
# "the actual servo motors are the same for the front and rear steering" (only the
# linkages differ), and the bandwidth is "approximately 8 Hz"; irs1 reuses it.
_IRS_FRONT_SERVO = SteerActuator(
    gain=0.35, natural_frequency=2 * math.pi * 8.0, damping=0.7, rate_limit=6.0
)

# IRS vehicle 2: irs-gym's canonical set.
register_vehicle(
    Vehicle(
        name="irs2",
        chassis=Chassis(
            mass=4.0,
            yaw_inertia=0.0730,  # the paper's torsional-pendulum result
            cg_to_front=0.115,
            cg_to_rear=0.155,
            cornering_stiffness_front=45.0,
            cornering_stiffness_rear=60.0,
        ),
        front_steer=_IRS_FRONT_SERVO,
        rear_steer=SteerActuator(
            gain=0.30, natural_frequency=2 * math.pi * 6.0, damping=0.8, rate_limit=6.0
        ),
        delay=0.015,
        design_speed=3.0,
        # The footprint is not in the paper's text: an
        # irs-gym assumption (a 1/10-scale body around the 0.270 m wheelbase).
        body=Body(length=0.40, width=0.19),
        source=(
            "irs-gym's canonical IRS vehicle 2 (the default car of every env). "
            + _IRS_SOURCE
            + " The body "
            "footprint (0.40 m x 0.19 m) is an irs-gym assumption."
        ),
    )
)


# IRS vehicle 1: "a simple 2WD front steer vehicle" (paper, Sec. II). irs-gym
# assumption, Table I style: lighter and shorter than irs2, understeering
# (K_us = 0.0204 rad/(m/s^2)); Iz close to a uniform box of the footprint,
# m (l^2 + w^2) / 12 = 0.047 kg m^2.
register_vehicle(
    Vehicle(
        name="irs1",
        chassis=Chassis(
            mass=3.2,  # assumed [kg]
            yaw_inertia=0.050,  # assumed [kg m^2]
            cg_to_front=0.110,  # assumed [m]
            cg_to_rear=0.140,  # assumed [m] (L = 0.250 m)
            cornering_stiffness_front=36.0,  # assumed [N/rad], both tires
            cornering_stiffness_rear=48.0,  # assumed [N/rad], both tires
        ),
        front_steer=_IRS_FRONT_SERVO,
        rear_steer=None,
        delay=0.015,  # the paper's COTS transmitter delay
        design_speed=3.0,  # the paper's test speed
        body=Body(length=0.38, width=0.18),  # assumed [m]
        source=(
            "IRS vehicle 1 (2WD, front steer only). " + _IRS_SOURCE + " Every chassis and "
            "body number is an irs-gym assumption chosen in the range of the scaled cars; "
            "the front servo (0.35 rad/V, 8 Hz, zeta 0.7, 6 rad/s) and the 15 ms delay "
            "are irs2's, since the paper says the IRS cars share one servo motor."
        ),
    )
)

# IRS vehicle 3: "a 4WS vehicle with independent drive motors for each wheel"
# (paper, Sec. II, Fig. 4). irs-gym assumption, Table I style: the four drive
# motors make it heavier, with a longer wheelbase and more yaw inertia than irs2
# (uniform box of the footprint: 0.115 kg m^2); understeering
# (K_us = 0.0147 rad/(m/s^2)). Same servo motor, with a heavier linkage load:
# slower servos than irs2's (7 Hz front, 5.5 Hz rear, assumed).
register_vehicle(
    Vehicle(
        name="irs3",
        chassis=Chassis(
            mass=5.5,  # assumed [kg]
            yaw_inertia=0.110,  # assumed [kg m^2]
            cg_to_front=0.140,  # assumed [m]
            cg_to_rear=0.160,  # assumed [m] (L = 0.300 m)
            cornering_stiffness_front=60.0,  # assumed [N/rad], both tires
            cornering_stiffness_rear=75.0,  # assumed [N/rad], both tires
        ),
        front_steer=SteerActuator(
            gain=0.35, natural_frequency=2 * math.pi * 7.0, damping=0.7, rate_limit=6.0
        ),
        rear_steer=SteerActuator(
            gain=0.30, natural_frequency=2 * math.pi * 5.5, damping=0.8, rate_limit=6.0
        ),
        delay=0.015,  # the paper's COTS transmitter delay
        design_speed=3.0,  # the paper's test speed
        body=Body(length=0.45, width=0.22),  # assumed [m]
        source=(
            "IRS vehicle 3 (4WS, independent drive motors). " + _IRS_SOURCE + " Every "
            "chassis, servo and body number is an irs-gym assumption; the delay is the "
            "paper's 15 ms."
        ),
    )
)


# --------------------------------------------------------------------------
# Full-size and 1/10 cars from public sources: chassis-only entries (their steer
# servos are not published), front_steer=None, rear_steer=None, delay 0.
# --------------------------------------------------------------------------


def load_proportional_cornering_stiffness(
    mass: float,
    cg_to_front: float,
    cg_to_rear: float,
    friction: float,
    stiffness_front: float,
    stiffness_rear: float,
) -> tuple[float, float]:
    """Axle cornering stiffnesses of a load-proportional tire model [N/rad].

    CommonRoad's and F1TENTH's single-track models write the lateral force of
    an axle as ``F_y = mu C_S F_z alpha`` with the static axle loads ``F_zf =
    m g b / L`` and ``F_zr = m g a / L``, so the linear model's per-axle
    stiffnesses are ``Cf = mu C_Sf m g b / L`` and ``Cr = mu C_Sr m g a / L``.

    Parameters
    ----------
    mass : float
        Vehicle mass m [kg].
    cg_to_front, cg_to_rear : float
        CG to front / rear axle, a and b [m].
    friction : float
        Friction coefficient mu [-].
    stiffness_front, stiffness_rear : float
        Normalized cornering stiffnesses C_Sf, C_Sr [1/rad].

    Returns
    -------
    cf, cr : float
        Front and rear axle cornering stiffness [N/rad].
    """
    wheelbase = cg_to_front + cg_to_rear
    cf = friction * stiffness_front * mass * GRAVITY * cg_to_rear / wheelbase
    cr = friction * stiffness_rear * mass * GRAVITY * cg_to_front / wheelbase
    return cf, cr


def _register_chassis_only(
    name: str, chassis: Chassis, design_speed: float, body: Body, source: str
) -> None:
    # A public-source car: no steer actuators, no delay.
    register_vehicle(
        Vehicle(
            name=name,
            chassis=chassis,
            front_steer=None,
            rear_steer=None,
            delay=0.0,
            design_speed=design_speed,
            body=body,
            source=source,
        )
    )


_COMMONROAD_SOURCE = (
    "CommonRoad vehicle models (Althoff, Koschi, Manzinger, 'CommonRoad: Composable "
    "benchmarks for motion planning on roads', IEEE IV 2017; commonroad-vehicle-models, "
    "PYTHON/vehiclemodels/parameters_vehicle{id}.py and vehicleModels_commonRoad.pdf): {car}, "
    "DOT vehicle-dynamics values converted to SI by the source: m = {m} kg, Iz = {iz} kg m^2 "
    "(sprung-mass yaw inertia I_z), a = {a} m, b = {b} m, length {l} m, width {w} m. Tires: "
    "friction mu = p_dy1 = 1.0489 and normalized cornering stiffness C_S = -p_ky1/p_dy1 = "
    "20.898 1/rad on both axles (the pdf's single-track parameters), giving per-axle "
    "Cf = mu C_S m g b / L and Cr = mu C_S m g a / L with g = 9.81 m/s^2 (computed here). "
    "Chassis only: the source's steering limits (|delta| <= {smax} rad, |delta'| <= 0.4 "
    "rad/s) describe no servo, so no SteerActuator is given; delay 0. The design speed "
    "25 m/s is an irs-gym choice."
)

# Published CommonRoad tire coefficients shared by vehicles 1-3.
_COMMONROAD_MU = 1.0489  # p_dy1, lateral friction [-]
_COMMONROAD_C_S = 20.898  # -p_ky1 / p_dy1, normalized cornering stiffness [1/rad]

for _id, _name, _car, _m, _iz, _a, _b, _l, _w, _smax in (
    (1, "commonroad_ford_escort", "vehicle 1, Ford Escort", 1225.8878, 1538.8534,
     0.88392, 1.50876, 4.298, 1.674, 0.910),
    (2, "commonroad_bmw_320i", "vehicle 2, BMW 320i", 1093.2952, 1791.5995,
     1.1561957, 1.4227171, 4.508, 1.610, 1.066),
    (3, "commonroad_vw_vanagon", "vehicle 3, VW Vanagon", 1478.8980, 2473.1177,
     1.1507916, 1.3211364, 4.569, 1.844, 1.023),
):  # fmt: skip
    _cf, _cr = load_proportional_cornering_stiffness(
        _m, _a, _b, _COMMONROAD_MU, _COMMONROAD_C_S, _COMMONROAD_C_S
    )
    _register_chassis_only(
        _name,
        Chassis(
            mass=_m,
            yaw_inertia=_iz,
            cg_to_front=_a,
            cg_to_rear=_b,
            cornering_stiffness_front=_cf,
            cornering_stiffness_rear=_cr,
            friction_coefficient=_COMMONROAD_MU,
        ),
        design_speed=25.0,
        body=Body(length=_l, width=_w),
        source=_COMMONROAD_SOURCE.format(
            id=_id, car=_car, m=_m, iz=_iz, a=_a, b=_b, l=_l, w=_w, smax=_smax
        ),
    )
del _id, _name, _car, _m, _iz, _a, _b, _l, _w, _smax, _cf, _cr

# F1TENTH 1/10 car: the default parameters of f1tenth/f1tenth_gym,
# gym/f110_gym/envs/f110_env.py (its single-track model uses CommonRoad's tire law).
_F1TENTH_MU = 1.0489  # mu [-]
_F1TENTH_C_SF = 4.718  # C_Sf [1/rad]
_F1TENTH_C_SR = 5.4562  # C_Sr [1/rad]
_F1TENTH_MASS = 3.74  # m [kg]
_F1TENTH_LF = 0.15875  # lf [m]
_F1TENTH_LR = 0.17145  # lr [m]
_f1_cf, _f1_cr = load_proportional_cornering_stiffness(
    _F1TENTH_MASS, _F1TENTH_LF, _F1TENTH_LR, _F1TENTH_MU, _F1TENTH_C_SF, _F1TENTH_C_SR
)
_register_chassis_only(
    "f1tenth",
    Chassis(
        mass=_F1TENTH_MASS,
        yaw_inertia=0.04712,  # I [kg m^2]
        cg_to_front=_F1TENTH_LF,
        cg_to_rear=_F1TENTH_LR,
        cornering_stiffness_front=_f1_cf,
        cornering_stiffness_rear=_f1_cr,
        friction_coefficient=_F1TENTH_MU,
    ),
    design_speed=5.0,
    body=Body(length=0.58, width=0.31),  # length, width [m]
    source=(
        "F1TENTH 1/10-scale car: default params of f1tenth/f1tenth_gym, "
        "gym/f110_gym/envs/f110_env.py: mu = 1.0489, C_Sf = 4.718 1/rad, C_Sr = 5.4562 "
        "1/rad, lf = 0.15875 m, lr = 0.17145 m, m = 3.74 kg, I = 0.04712 kg m^2, "
        "width 0.31 m, length 0.58 m. Per-axle Cf = mu C_Sf m g lr / L and "
        "Cr = mu C_Sr m g lf / L with g = 9.81 m/s^2 (computed here). Chassis only: "
        "the source gives a steering angle limit of 0.4189 rad and a steering velocity "
        "limit of 3.2 rad/s but no servo dynamics, so no SteerActuator; delay 0. The "
        "design speed 5 m/s is an irs-gym choice."
    ),
)

# Rajamani's sedan: the numerical example of R. Rajamani, Vehicle Dynamics and
# Control, 2nd ed., Springer 2012, ch. 2/3 (lateral dynamics / lane keeping).
_RAJAMANI_C_ALPHA_PER_TIRE = 80000.0  # C_alpha per tire [N/rad]; two tires per axle
_register_chassis_only(
    "rajamani_sedan",
    Chassis(
        mass=1573.0,  # m [kg]
        yaw_inertia=2873.0,  # Iz [kg m^2]
        cg_to_front=1.1,  # lf [m]
        cg_to_rear=1.58,  # lr [m]
        cornering_stiffness_front=2 * _RAJAMANI_C_ALPHA_PER_TIRE,
        cornering_stiffness_rear=2 * _RAJAMANI_C_ALPHA_PER_TIRE,
    ),
    design_speed=25.0,
    # Not in the source: an irs-gym assumption for a mid-size sedan.
    body=Body(length=4.8, width=1.8),
    source=(
        "R. Rajamani, Vehicle Dynamics and Control, 2nd ed., Springer 2012, numerical "
        "example of ch. 2/3 (chapter and page not verified by irs-gym): m = 1573 kg, "
        "Iz = 2873 kg m^2, lf = 1.1 m, lr = 1.58 m, C_alpha = 80000 N/rad per tire "
        "(Cf = Cr = 2 x 80000 = 160000 N/rad per axle). The source gives no friction "
        "coefficient (the default 1.0 is kept) and no body size: the 4.8 m x 1.8 m "
        "footprint is an irs-gym assumption. Chassis only, delay 0; the design speed "
        "25 m/s is an irs-gym choice."
    ),
)
