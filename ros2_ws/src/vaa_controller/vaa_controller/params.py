"""Every parameter of mc_att_vel_controller, flat, with units and ranges (one place).

``config/mc_att_vel_controller.yaml`` lists them for the node (a test keeps
the two equal); ``RANGES`` gives (min, max, unit and meaning) and the node
declares the same ranges. ``ControllerParams.build()`` turns the flat values
into the cores' parameter objects (FlightControlParams, SupervisorParams),
which validate the combinations (e.g. hold timeout < land timeout).
"""

from __future__ import annotations

import dataclasses
import math

from vaa_controller.attitude_controller import AttitudeControlParams
from vaa_controller.flight_controller import FlightControlParams
from vaa_controller.manual import ManualParams
from vaa_controller.mixer import MixerGeometry
from vaa_controller.pid_velocity_controller import PidVelocityParams
from vaa_controller.supervisor import SupervisorParams
from vaa_controller.velocity_controller import VelocityControlParams


@dataclasses.dataclass(frozen=True)
class ControllerParams:
    """Flat parameters of the node; see RANGES for units and limits."""

    # vehicle model as the controller believes it
    mass: float = 1.5
    drag_coefficient: float = 0.05
    # velocity loop (Sec. 4, eqs. 13-20)
    velocity_law: str = 'paper'
    kp_velocity_xy: float = 4.0
    kp_velocity_z: float = 5.0
    ki_velocity_xy: float = 4.0
    ki_velocity_z: float = 6.0
    k_delta: float = 0.01
    integral_input_max: float = 1.0
    delta_max: float = 5.0
    velocity_reference_wn: float = 5.0
    # outer position loop and limits
    kp_position_xy: float = 1.5
    kp_position_z: float = 1.5
    velocity_max_xy: float = 3.0
    velocity_max_z: float = 1.5
    tilt_max_deg: float = 25.0
    thrust_min: float = 0.5
    thrust_max: float = 41.0
    # attitude loop (Bangura et al. 2014 style) and yaw-rate PI
    k_attitude: float = 7.0
    k_attitude_yaw: float = 3.0
    k_rate_xy: float = 18.0
    k_rate_z: float = 10.0
    k_i_yaw_rate: float = 5.0
    rate_max_xy: float = 4.0
    rate_max_z: float = 2.0
    # manual flight (RC)
    manual_tilt_max_deg: float = 30.0
    manual_yaw_rate_max_deg: float = 120.0
    manual_velocity_max: float = 2.0
    manual_thrust_full: float = 29.42     # about 2 m g: hover at mid-stick
    rc_timeout: float = 0.5
    arm_throttle_max: float = -0.8
    # failsafes
    estimator_timeout: float = 0.5
    setpoint_hold_timeout: float = 0.5
    setpoint_land_timeout: float = 5.0
    land_speed: float = 0.5
    touchdown_time: float = 1.0

    def validate(self) -> ControllerParams:
        """Raise ValueError naming the first value outside RANGES; return self."""
        if self.velocity_law not in ('paper', 'pid'):
            raise ValueError(f"velocity_law = {self.velocity_law!r}: use 'paper' or 'pid'")
        for f in dataclasses.fields(self):
            if f.name in RANGES:
                low, high, text = RANGES[f.name]
                value = getattr(self, f.name)
                if not (isinstance(value, int | float) and math.isfinite(value)
                        and low <= value <= high):
                    raise ValueError(f'{f.name} = {value!r} is not in [{low}, {high}] ({text})')
        return self

    def build(self) -> tuple[FlightControlParams, SupervisorParams, float]:
        """(flight-controller params, supervisor params, estimator timeout [s])."""
        self.validate()
        tilt = math.radians(self.tilt_max_deg)
        velocity = VelocityControlParams(
            mass=self.mass, drag_coefficient=self.drag_coefficient,
            kp=(self.kp_velocity_xy, self.kp_velocity_xy, self.kp_velocity_z),
            ki=(self.ki_velocity_xy, self.ki_velocity_xy, self.ki_velocity_z),
            k_delta=self.k_delta, integral_input_max=self.integral_input_max,
            delta_max=self.delta_max, tilt_max=tilt, thrust_min=self.thrust_min,
            thrust_max=self.thrust_max)
        attitude = AttitudeControlParams(
            k_q=self.k_attitude, k_q_yaw=self.k_attitude_yaw,
            k_rate=(self.k_rate_xy, self.k_rate_xy, self.k_rate_z),
            k_i_yaw_rate=self.k_i_yaw_rate,
            rate_max=(self.rate_max_xy, self.rate_max_xy, self.rate_max_z))
        pid = PidVelocityParams(mass=self.mass, tilt_max=tilt, thrust_min=self.thrust_min,
                                thrust_max=self.thrust_max)
        flight = FlightControlParams(
            velocity=velocity, attitude=attitude, mixer=MixerGeometry(),
            kp_position=(self.kp_position_xy, self.kp_position_xy, self.kp_position_z),
            v_max_xy=self.velocity_max_xy, v_max_z=self.velocity_max_z,
            velocity_law=self.velocity_law, velocity_reference_wn=self.velocity_reference_wn,
            pid=pid)
        manual = ManualParams(
            tilt_max=math.radians(self.manual_tilt_max_deg),
            yaw_rate_max=math.radians(self.manual_yaw_rate_max_deg),
            velocity_max=self.manual_velocity_max, thrust_full=self.manual_thrust_full,
            rc_timeout=self.rc_timeout)
        supervisor = SupervisorParams(
            hold_timeout=self.setpoint_hold_timeout, land_timeout=self.setpoint_land_timeout,
            land_speed=self.land_speed, touchdown_time=self.touchdown_time,
            arm_throttle_max=self.arm_throttle_max, manual=manual)
        return flight, supervisor, self.estimator_timeout


#: name -> (min, max, unit and meaning); the node declares these ranges too.
RANGES: dict[str, tuple[float, float, str]] = {
    'mass': (0.05, 50.0, 'kg, vehicle mass as the controller believes it'),
    'drag_coefficient': (0.0, 1.0, 's/m, rotor-drag coefficient c (eq. 4)'),
    'kp_velocity_xy': (0.1, 50.0, '1/s, velocity gain Kp, x and y (eq. 15a)'),
    'kp_velocity_z': (0.1, 50.0, '1/s, velocity gain Kp, z'),
    'ki_velocity_xy': (0.0, 100.0, '1/s^2, integral gain Ki, x and y (after eq. 20)'),
    'ki_velocity_z': (0.0, 100.0, '1/s^2, integral gain Ki, z'),
    'k_delta': (0.0, 10.0, '1/s, integrator leak K_delta (after eq. 20)'),
    'integral_input_max': (0.01, 10.0, 'm/s, bound of Sat(~V) fed to the integrator'),
    'delta_max': (0.1, 20.0, 'm/s^2, bound of the integrator delta_hat'),
    'velocity_reference_wn': (0.5, 50.0, 'rad/s, velocity reference model frequency'),
    'kp_position_xy': (0.1, 20.0, '1/s, position gain, x and y'),
    'kp_position_z': (0.1, 20.0, '1/s, position gain, z'),
    'velocity_max_xy': (0.1, 20.0, 'm/s, horizontal speed limit'),
    'velocity_max_z': (0.1, 10.0, 'm/s, vertical speed limit'),
    'tilt_max_deg': (5.0, 80.0, 'deg, tilt limit of the thrust direction'),
    'thrust_min': (0.0, 1000.0, 'N, collective thrust lower limit in flight'),
    'thrust_max': (0.1, 1000.0, 'N, collective thrust upper limit'),
    'k_attitude': (0.1, 100.0, '1/s, roll/pitch attitude gain'),
    'k_attitude_yaw': (0.1, 100.0, '1/s, yaw attitude gain'),
    'k_rate_xy': (0.1, 500.0, '1/s, roll/pitch rate gain'),
    'k_rate_z': (0.1, 500.0, '1/s, yaw rate gain'),
    'k_i_yaw_rate': (0.0, 500.0, '1/s^2, yaw-rate integral gain (the paper\'s PI)'),
    'rate_max_xy': (0.1, 20.0, 'rad/s, roll/pitch rate limit'),
    'rate_max_z': (0.1, 20.0, 'rad/s, yaw rate limit'),
    'manual_tilt_max_deg': (1.0, 80.0, 'deg, full roll/pitch stick'),
    'manual_yaw_rate_max_deg': (1.0, 720.0, 'deg/s, full yaw stick'),
    'manual_velocity_max': (0.1, 20.0, 'm/s, full stick in velocity-stick mode'),
    'manual_thrust_full': (0.1, 1000.0, 'N, collective thrust at full throttle'),
    'rc_timeout': (0.05, 10.0, 's, RC older than this is lost'),
    'arm_throttle_max': (-1.0, 1.0, '-, throttle stick must be below this to arm'),
    'estimator_timeout': (0.01, 5.0, 's, estimate older than this is invalid'),
    'setpoint_hold_timeout': (0.05, 10.0, 's, no setpoint -> hold position'),
    'setpoint_land_timeout': (0.1, 60.0, 's, no setpoint -> land'),
    'land_speed': (0.05, 3.0, 'm/s, descent speed of failsafe landings'),
    'touchdown_time': (0.0, 10.0, 's, on the ground this long -> disarm'),
}


def config_yaml(params: ControllerParams | None = None) -> str:
    """The text of config/mc_att_vel_controller.yaml for ``params`` (default values)."""
    p = params or ControllerParams()
    lines = ['# Parameters of mc_att_vel_controller (mc_att_vel_controller_node.py).',
             '# Generated from vaa_controller.params.ControllerParams (units and ranges: RANGES).',
             '# Read once at start. Use: --ros-args --params-file mc_att_vel_controller.yaml',
             'mc_att_vel_controller:', '  ros__parameters:']
    for f in dataclasses.fields(p):
        value = getattr(p, f.name)
        if f.name in RANGES:
            low, high, text = RANGES[f.name]
            lines.append(f'    {f.name}: {value!r}  # {text}; range [{low}, {high}]')
        else:
            lines.append(f"    {f.name}: '{value}'  # 'paper' (Sec. 4) or 'pid' (PX4-style "
                         'baseline)')
    return '\n'.join(lines) + '\n'
