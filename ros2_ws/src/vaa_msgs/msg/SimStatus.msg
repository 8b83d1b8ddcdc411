# Status of the live simulator (vaa_sim sim node), about 2 Hz. No frames.
# Wall time is the simulator host's monotonic clock; simulated time is /clock.
# docs/SIMULATOR.md, "Lockstep and real time", explains every field.

std_msgs/Header header          # stamp: simulation time

uint8 MODE_REALTIME=0           # free-running: physics paced by the wall clock
uint8 MODE_LOCKSTEP=1           # each control period waits for the flight stack's command
uint8 mode                      # MODE_REALTIME or MODE_LOCKSTEP

float64 sim_time                # [s] simulated time since the simulation started
float64 real_time_factor        # [-] simulated s per wall s over the last window (about 2 s of wall time)
bool lockstep_engaged           # lockstep: a flight stack answers (false before the first command or after it went quiet)
uint64 control_periods          # IMU samples published since start
uint64 periods_missed           # since start: lockstep, periods advanced after lockstep_timeout without the command;
                                # realtime, IMU samples with no command before the next sample
uint32 periods_missed_recent    # the same over the last 2 s of simulated time
bool at_speed                   # the last 2 s of simulated time: every control period got its command in time
                                # (free-running: at most 1 % of them late)
float64 latency_p50             # [s] wall time from an IMU sample's publication to its ActuatorCommand's arrival,
float64 latency_p99             #     over the last window (NaN while no command matched): median, 99th percentile
float64 latency_max             # [s] and the largest
float64 worst_tilt              # [rad] worst true tilt so far (referee)
bool unsafe                     # the referee judged the flight unsafe (tilt beyond its limit, or ground contact outside a landing)
string message                  # the referee's verdict or the latest lockstep event, one line
