"""Pure, batched math of the IRS plant: no Gymnasium here.

Submodules
----------
bicycle
    Linear bicycle model: matrices, transfer functions, handling figures.
actuator
    Steer servo, Pade delay, rate-limit clamp.
chain
    Bicycle model and servos in series; command-volts -> yaw-rate transfer functions.
zoh
    Exact zero-order hold and its lift to the control period.
plant
    The batched plant (:class:`Plant`), on the compiled period.
reference
    The DAC reference model.
period
    The compiled control period every simulation runs.
treadmill
    The treadmill subpackage: belt speed, its position servo and the car's
    pose on the belt (``treadmill.belt``), their parameters
    (``treadmill.params``), the car's footprint corners and their distance to
    the belt edges (``treadmill.footprint``).
sensor_arm
    Three-link measuring arm kinematics, encoder quantization, measured pose
    and yaw-rate estimate (functions ``sensor_arm.forward_kinematics``,
    ``inverse_kinematics``, ``measured_pose``, ``yaw_rate_step``, ...).
tires
    Saturating tire models and the nonlinear single-track chassis they drive.
tire_period
    One control period with saturating tires, compiled (RK4 per plant step).
lanes
    The linear period's lanes: a group of envs side by side, one per SIMD lane.
plant_row
    The linear period's parameter row: its layout and its builder.
parameter_table
    Per-env parameter rows of the compiled simulators, cached per (vehicle, speed).
layout
    Named columns of the packed arrays the compiled simulators share.
random_stream
    Counter-based random streams of the envs' episodes, compiled.
compiled
    How the project's numba kernels compile (``jit``) and are called (``bind``).
blas
    One BLAS thread for the small matrix computations.
"""

from irs_gym.dynamics.bicycle import BicycleModel, bicycle_matrices, yaw_rate_polynomials
from irs_gym.dynamics.chain import ChainConfig, chain_matrices, plant_transfer_function
from irs_gym.dynamics.plant import Plant, PlantStepFlags
from irs_gym.dynamics.sensor_arm import SensorArmParams, YawRateFilterParams, YawRateState
from irs_gym.dynamics.treadmill import BeltParams, PositionServoParams, TreadmillState

__all__ = [
    "BeltParams",
    "BicycleModel",
    "ChainConfig",
    "Plant",
    "PlantStepFlags",
    "PositionServoParams",
    "SensorArmParams",
    "TreadmillState",
    "YawRateFilterParams",
    "YawRateState",
    "bicycle_matrices",
    "chain_matrices",
    "plant_transfer_function",
    "yaw_rate_polynomials",
]
