"""Gains and settings of av_estimator, with units, defaults and ranges.

Names follow the paper (Bangura et al. 2015, eqs. 6-11): ``k1_*`` belong to
Filter 1 (body frame), ``k2_*`` to Filter 2 (inertial frame), ``*c`` to the
coupling innovations. Defaults were tuned on the simulator (docs/ESTIMATOR.md
explains the choice: pole placement of the velocity/tilt loops, then
seeded runs of the figure8, wind_gusts and mocap_dropout scenarios).
``config/av_estimator.yaml`` lists them for the node: it is generated from
here (``python -m vaa_estimator.params > config/av_estimator.yaml``; a test
checks that it is; ``--gps`` writes ``config/av_estimator_gps.yaml``, the
GNSS overlay ``GPS_PROFILE``), so the node, ``vaa replay`` and the batch runs share one
set of defaults. ``RANGES`` is the one table both use to validate.
"""

from __future__ import annotations

import dataclasses
import math

GRAVITY = 9.80665  # [m/s^2]


class EstimatorParameterError(ValueError):
    """A parameter is unknown, not finite or out of its range."""


@dataclasses.dataclass(frozen=True)
class EstimatorParams:
    """Everything av_estimator needs; see RANGES for units and limits."""

    # Filter 1 (body frame, eqs. 6-8)
    k1_v: float = 20.0           # [1/s] velocity innovation (7a)
    k1_r: float = 0.02           # [s^2/m^2] attitude from velocity (6c, 7b), without aiding
    k1_r_aided: float = 0.0      # [s^2/m^2] the same while inertial aiding is valid
    k1_u: float = 0.02           # [s/m^2] gravity scale u1 (6d)
    k1_ba: float = 0.05          # [1/s^2] accelerometer bias (6e)
    k1_bw: float = 0.0           # [s/m^2] gyro bias from the attitude innovation (6f)
    k1_vc: float = 0.0           # [1/s] coupling of V1 to R1^T (v2 - W) (8a)
    k1_rc: float = 2.0           # [1/s] coupling of R1 to R2 (8b)
    # Filter 2 (inertial frame, eqs. 9-11)
    k2_v: float = 6.0            # [1/s] velocity innovation (10b)
    k2_r: float = 0.042          # [s^2/m^2] attitude from velocity (9b, 10a)
    k2_r_yaw: float = 0.0        # [s^2/m^2] heading from velocity: the vertical part of D2r
    specific_force_time: float = 0.1   # [s] low-pass of the specific force in D2r (10a)
    k2_u: float = 0.02           # [s/m^2] gravity scale u2 (9c)
    k2_ba: float = 0.05          # [1/s^2] accelerometer bias (9e)
    k2_ba_pinned: float = 2.0    # [1/s^2] the same while the mocap attitude pins the tilt
    k2_bw: float = 0.02          # [s/m^2] gyro bias (9f)
    k2_vc: float = 0.0           # [1/s] coupling of v2 - W to R1 V1 (11a)
    k2_rc: float = 0.0           # [1/s] coupling of R2 to R1 (11b)
    k_w: float = 5.0             # [1/s] wind (9d)
    k_bac: float = 0.5           # [1/s] accelerometer-bias coupling b1a <-> b2a (6e, 9e)
    k_bwc: float = 0.5           # [1/s] gyro-bias coupling (b1w <- b2w aided, b2w <- b1w not)
    # yaw
    k_mag: float = 0.1           # [1/s] magnetometer yaw correction (7c), rad/s per rad
    k_mag_bias: float = 0.0      # [1/s^2] gyro z bias from the magnetometer
    k_vicon_yaw: float = 1.5     # [1/s] motion-capture yaw alignment (eq. 21)
    k_vicon_bias: float = 1.5    # [1/s^2] gyro bias from the mocap attitude error
    k_vicon_tilt: float = 5.0    # [1/s] mocap roll/pitch alignment (0: yaw only, as eq. 21)
    # drag model (eq. 4)
    drag_coefficient: float = 0.05      # [s/m] initial c of K_r = diag(c, c, 0)
    drag_adapt: bool = True             # estimate c online while aiding is valid
    drag_adapt_time: float = 20.0       # [s] forgetting time of the c estimate
    drag_coefficient_std: float = 0.025  # [s/m] uncertainty of drag_coefficient (a guess by
    #                                      default; vaa calibrate drag writes its own); the
    #                                      online c replaces it once its std is smaller
    drag_confidence: float = 0.1        # [-] relative std of c below which c (and the wind)
    #                                     count as known
    drag_adapt_range: float = 3.0       # [-] adapted c stays within [c0 / k, c0 k]
    drag_adapt_min_samples: int = 1000  # [-] samples (5 s at 200 Hz) before the first fit
    thrust_accel_min: float = 4.0       # [m/s^2] drag inversion only when -a_z exceeds this
    drag_accel_time: float = 0.0        # [s] low-pass of the specific force of the drag
    #                                     inversion (eq. 4): rotor vibration of several m/s^2
    flight_current_min: float = 4.0     # [A] total ESC current below this = on the ground
    ground_margin: float = 0.05         # [m] within this of the start height and still = ground
    k1_vc_ground: float = 5.0           # [1/s] on the ground V1 follows R1^T (v2 - W)
    # aiding, gating, start-up
    aiding_timeout: float = 0.2         # [s] velocity measurement older than this = aiding lost
    velocity_gate: float = 1.5          # [m/s] innovations are saturated at this norm ...
    gate_reset_time: float = 1.0        # [s] ... and above 5x it for this long, v2 restarts
    vz_leak: float = 0.5                # [1/s] without aiding, V1_z relaxes to 0 (no barometer)
    coupling_dropout: float = 2.0       # [1/s] without aiding, Filter 2 follows Filter 1
    init_duration: float = 0.5          # [s] averaging window while still (Remark 3)
    init_timeout: float = 3.0           # [s] initialise anyway (in motion) after this
    still_gyro: float = 0.1             # [rad/s] max |gyro| to count as still
    still_accel: float = 0.5            # [m/s^2] max | |a| - g | to count as still
    still_velocity: float = 0.1         # [m/s] max mocap/GPS speed to count as still
    accel_excitation: float = 1.0       # [m/s^2] horizontal acceleration that makes the
    #                                     accelerometer bias observable without mocap attitude
    imu_dt_max: float = 0.05            # [s] larger gaps are not integrated (counted)
    gyro_bias_max: float = 0.35         # [rad/s] bias estimates clamped here (MPU-6000: 20 deg/s)
    accel_bias_max: float = 1.0         # [m/s^2] (MPU-6000: 80 mg)
    accel_limit: float = 160.0          # [m/s^2] |a| above this = invalid sample
    gyro_limit: float = 35.0            # [rad/s] |w| above this = invalid sample
    # magnetometer
    mag_declination: float = math.radians(12.5)   # [rad] east of north (default: Canberra)
    mag_hard_iron: tuple[float, float, float] = (0.0, 0.0, 0.0)   # [T] FRD offset removed
    mag_current_coefficients: tuple[float, ...] = (0.0,) * 12     # [T/A] 3x4 row-major
    mag_timeout: float = 0.1            # [s] mag sample older than this is not used
    mag_norm_tolerance: float = 0.3     # [-] reject if | |m| / |m_ref| - 1 | exceeds this
    mag_dip_tolerance: float = 0.26     # [rad] reject if the dip of R m is this far from m_ref's
    mag_field_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)   # [T] the earth's field at the
    #                                     site (World Magnetic Model); zeros = the field seen at
    #                                     start-up (a magnetometer near steel on the ground)
    esc_timeout: float = 0.5            # [s] ESC currents older than this count as zero

    def validate(self) -> EstimatorParams:
        """Raise EstimatorParameterError for any value outside RANGES; return self."""
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in RANGES:
                low, high, _ = RANGES[f.name]
                if not (isinstance(value, int | float) and math.isfinite(value)
                        and low <= value <= high):
                    raise EstimatorParameterError(
                        f'{f.name} = {value!r} is not in [{low}, {high}] ({RANGES[f.name][2]})')
        if (len(self.mag_hard_iron) != 3 or len(self.mag_current_coefficients) != 12
                or len(self.mag_field_ned) != 3):
            raise EstimatorParameterError('mag_hard_iron and mag_field_ned need 3 values and '
                                          'mag_current_coefficients 12 (3 x 4)')
        if not all(math.isfinite(v) for v in (*self.mag_hard_iron, *self.mag_field_ned,
                                               *self.mag_current_coefficients)):
            raise EstimatorParameterError('magnetometer calibration values must be finite')
        return self


#: name -> (min, max, unit and meaning); the node declares these ranges too.
RANGES: dict[str, tuple[float, float, str]] = {
    'k1_v': (0.0, 100.0, '1/s, Filter 1 velocity gain'),
    'k1_r': (0.0, 10.0, 'Filter 1 attitude-from-velocity gain, unaided'),
    'k1_r_aided': (0.0, 10.0, 'Filter 1 attitude-from-velocity gain, aided'),
    'k1_u': (0.0, 10.0, 'Filter 1 gravity-scale gain'),
    'k1_ba': (0.0, 10.0, 'Filter 1 accelerometer-bias gain'),
    'k1_bw': (0.0, 10.0, 'Filter 1 gyro-bias gain'),
    'k1_vc': (0.0, 100.0, '1/s, Filter 1 velocity coupling'),
    'k1_rc': (0.0, 100.0, '1/s, Filter 1 attitude coupling'),
    'k2_v': (0.0, 100.0, '1/s, Filter 2 velocity gain'),
    'k2_r': (0.0, 10.0, 'Filter 2 attitude-from-velocity gain'),
    'k2_r_yaw': (0.0, 100.0, 'Filter 2 heading-from-velocity gain (vertical part of D2r)'),
    'specific_force_time': (0.001, 10.0, 's, low-pass of the specific force in D2r'),
    'k2_u': (0.0, 10.0, 'Filter 2 gravity-scale gain'),
    'k2_ba': (0.0, 10.0, 'Filter 2 accelerometer-bias gain'),
    'k2_ba_pinned': (0.0, 10.0, 'Filter 2 accelerometer-bias gain, tilt pinned by mocap'),
    'k2_bw': (0.0, 10.0, 'Filter 2 gyro-bias gain'),
    'k2_vc': (0.0, 100.0, '1/s, Filter 2 velocity coupling'),
    'k2_rc': (0.0, 100.0, '1/s, Filter 2 attitude coupling'),
    'k_w': (0.0, 100.0, '1/s, wind gain'),
    'k_bac': (0.0, 100.0, '1/s, accelerometer-bias coupling'),
    'k_bwc': (0.0, 100.0, '1/s, gyro-bias coupling'),
    'k_mag': (0.0, 100.0, '1/s, magnetometer yaw gain'),
    'k_mag_bias': (0.0, 10.0, '1/s^2, gyro bias from magnetometer'),
    'k_vicon_yaw': (0.0, 100.0, '1/s, mocap yaw gain (eq. 21)'),
    'k_vicon_bias': (0.0, 10.0, '1/s^2, gyro bias from the mocap attitude'),
    'k_vicon_tilt': (0.0, 100.0, '1/s, mocap roll/pitch gain (0 = yaw only)'),
    'drag_coefficient': (0.001, 2.0, 's/m, rotor-drag coefficient c'),
    'drag_adapt_time': (0.5, 1000.0, 's, forgetting time of c'),
    'drag_adapt_range': (1.0, 100.0, '-, bound factor of the adapted c'),
    'drag_adapt_min_samples': (1, 10**7, '-, samples before the first fit of c'),
    'drag_coefficient_std': (0.0, 2.0, 's/m, uncertainty of the configured c'),
    'drag_confidence': (0.0, 1.0, '-, relative std of c below which c and wind are known'),
    'thrust_accel_min': (0.0, 20.0, 'm/s^2, minimum -a_z for the drag inversion'),
    'drag_accel_time': (0.0, 10.0, 's, low-pass of the drag inversion specific force (0 = none)'),
    'flight_current_min': (0.0, 1000.0, 'A, total ESC current below which it is landed'),
    'ground_margin': (0.0, 5.0, 'm, height band of ground detection'),
    'k1_vc_ground': (0.0, 100.0, '1/s, V1 coupling on the ground'),
    'aiding_timeout': (0.01, 10.0, 's, velocity aiding staleness'),
    'velocity_gate': (0.05, 100.0, 'm/s, innovation gate'),
    'gate_reset_time': (0.05, 100.0, 's, persistent rejection -> reset'),
    'vz_leak': (0.0, 10.0, '1/s, V1_z relaxation without aiding'),
    'coupling_dropout': (0.0, 100.0, '1/s, Filter 2 -> Filter 1 without aiding'),
    'init_duration': (0.05, 30.0, 's, start-up averaging window'),
    'init_timeout': (0.1, 60.0, 's, start-up in motion after this'),
    'still_gyro': (0.0, 10.0, 'rad/s, stillness threshold'),
    'still_accel': (0.0, 10.0, 'm/s^2, stillness threshold'),
    'still_velocity': (0.0, 10.0, 'm/s, stillness threshold on the mocap/GPS speed'),
    'accel_excitation': (0.0, 50.0, 'm/s^2, acceleration for accel-bias observability'),
    'imu_dt_max': (0.001, 1.0, 's, largest IMU gap integrated'),
    'gyro_bias_max': (0.0, 10.0, 'rad/s, gyro bias clamp'),
    'accel_bias_max': (0.0, 10.0, 'm/s^2, accelerometer bias clamp'),
    'accel_limit': (1.0, 1000.0, 'm/s^2, plausible accelerometer magnitude'),
    'gyro_limit': (0.1, 100.0, 'rad/s, plausible gyro magnitude'),
    'mag_declination': (-math.pi, math.pi, 'rad, magnetic declination (east positive)'),
    'mag_timeout': (0.001, 10.0, 's, magnetometer staleness'),
    'mag_norm_tolerance': (0.01, 10.0, '-, magnetometer norm gate'),
    'mag_dip_tolerance': (0.0, math.pi, 'rad, magnetometer dip (inclination) gate'),
    'esc_timeout': (0.01, 10.0, 's, ESC current staleness'),
}


#: What GNSS velocity aiding changes of the defaults (``vaa replay --aiding gps`` and the
#: outdoor graph put these under the user's own values). A receiver at 5-10 Hz whose
#: velocity arrives 0.1-0.2 s late is older than the 0.2 s of the 40 Hz mocap between two
#: samples, and its speed noise on the ground (0.05-0.1 m/s) is above the mocap's.
GPS_PROFILE: dict[str, float] = {
    'aiding_timeout': 1.5,      # [s] two samples at 2 Hz (PX4's default log rate) + latency
    'still_velocity': 0.5,      # [m/s] a parked receiver's speed noise (0.08 m/s horizontal,
    #                             0.15 vertical: 0.3 broke every still window of the outdoor
    #                             scenario, the gyro bias was never measured: 19 deg of yaw)
    'mag_timeout': 0.6,         # [s] magnetometers of real logs run at 2-50 Hz
    'k2_bw': 0.0,               # [s^2/m^2] no gyro bias from D2r: GNSS innovations of 0.1-1 m/s
    #                             made it a tilt oscillator (real logs: tilt 5 -> 1.5 deg RMS);
    #                             the still window on the ground gives the bias
    'k2_r_yaw': 0.25,           # [s^2/m^2] heading from GNSS velocity while accelerating: a
    #                             30 deg heading error in an aggressive simulated flight without
    #                             magnetometer is below 1 deg after 5 s (0: it diverges to 96 deg)
    'drag_accel_time': 0.05,    # [s] the drag model's specific force low-passed: rotor
    #                             vibration (outdoor scenario) made V1 0.93 m/s RMS, 0.60 with it
    #                             (0.34 without vibration); on the quiet simulated IMU of the mocap
    #                             figure-eight it costs 0.03 m/s of wind, so it is not the default
    'k_mag': 0.05,              # [1/s] a slow magnetometer pull: in the fast yaw turns of the
    #                             real logs (3 rad/s, 36 A) the gyro alone follows EKF2 better
    'k2_ba': 0.2,               # [1/s^2] accelerometer bias: EKF2 finds 0.2-0.4 m/s^2 on real
    'accel_excitation': 0.0,    # [m/s^2] logs (1-2 deg of tilt); the heading changes of a flight
    #                             make it observable, so it integrates whenever aided
}


#: The node's own parameter (not a filter setting), listed at the end of the YAML.
NODE_PARAMETERS = ('    # node parameter (not a filter gain):\n'
                   '    telemetry_rate: 20.0  # Hz, /uav/estimator/telemetry, the state the '
                   'radio carries to the ground; range [0, 200], 0 = none\n')


def _yaml_value(value: object) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, tuple):
        return '[' + ', '.join(repr(float(v)) for v in value) + ']'
    return repr(value)


def ros_parameter_yaml() -> str:
    """The ROS parameter file of av_estimator with every default of EstimatorParams."""
    lines = ['# Parameters of av_estimator (vaa_estimator/av_estimator_node.py).',
             '# Generated by `python -m vaa_estimator.params` from '
             'vaa_estimator.params.EstimatorParams',
             '# (units and ranges in RANGES there); edit the defaults there, not here.',
             'av_estimator:', '  ros__parameters:']
    for f in dataclasses.fields(EstimatorParams):
        line = f'    {f.name}: {_yaml_value(f.default)}'
        if f.name in RANGES:
            low, high, text = RANGES[f.name]
            line += f'  # {text}; range [{low:g}, {high:g}]'
        lines.append(line)
    return '\n'.join(lines) + '\n' + NODE_PARAMETERS


def gps_parameter_yaml() -> str:
    """The overlay of GNSS aiding (``GPS_PROFILE``) as a ROS parameter file, after the defaults."""
    lines = ['# GNSS velocity aiding overlay of av_estimator: load after av_estimator.yaml',
             '# (the outdoor graph; vaa replay --aiding gps applies the same values).',
             '# Generated by `python -m vaa_estimator.params --gps` from '
             'vaa_estimator.params.GPS_PROFILE.',
             'av_estimator:', '  ros__parameters:']
    for name, value in GPS_PROFILE.items():
        low, high, text = RANGES[name]
        lines.append(f'    {name}: {_yaml_value(value)}  # {text}; range [{low:g}, {high:g}]')
    return '\n'.join(lines) + '\n'


if __name__ == '__main__':
    import sys
    print(gps_parameter_yaml() if sys.argv[1:] == ['--gps'] else ros_parameter_yaml(), end='')
