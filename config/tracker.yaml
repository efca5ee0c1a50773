# tn-tracker: Supervisor + on-manifold MPC. Every key is optional (defaults and bounds in
# libs/control/include/tn/control/{tracker_core,mpc,join,guard,delay,supervisor}.hpp); unknown keys are rejected.
rate: 100.0                # [Hz] control cycles per second of the tn clock (the sim clock in SITL)
odometry_timeout: 0.05     # [s] older odometry: no command (the flight controller's failsafe takes over)
imu_timeout: 0.05          # [s] older IMU: heartbeat DEGRADED
predict_odometry: true     # predict the odometry from its stamp to when the command takes effect (the measured
                           # delay), flying the commands already sent (libs/control predictor.hpp)
late_threshold: 0.02       # [s] a cycle predicting further than this is late (counted in the heartbeat: late=, late_max_ms=)
max_prediction: 0.1        # [s] longest prediction
planner_node: tn-planner   # heartbeats of this node keep the plan "fresh"
heartbeat_period: 0.2      # [s] wall, own heartbeat
realtime:
  enabled: false           # SCHED_FIFO for the control loop (tracker 80 > driver 70 > planner 60 > mapper 50)
  priority: 80
mpc:
  horizon: 20              # N steps
  dt: 0.02                 # [s] per step: N*dt = 0.4 s
  weights:
    position: [400.0, 400.0, 500.0]
    velocity: [20.0, 20.0, 20.0]
    attitude: [10.0, 10.0, 5.0]
    thrust: 0.05
    body_rate: [0.1, 0.1, 0.1]
    terminal_factor: 4.0
  model:
    thrust_lag: true
    drag: true
    rate_time_constant: 0.05  # [s] the flight controller's body-rate loop (first order); SITL torque loop 1/rate_gain = 1/20
  limits:
    position_error: 1.0    # [m] cap of the error fed to the QP
    velocity_error: 3.0    # [m/s]
  yaw:
    mode: constant         # tangent | constant (the body is symmetric about its thrust axis and the
                           # LiDAR sees 360 deg: a fixed heading avoids yaw flips when a plan reverses)
    v_min: 0.3             # [m/s]
  qp:
    max_iterations: 50
join:                      # a plan the vehicle is not on (a restart mid-flight) is joined from the vehicle's state
  enabled: true
  position: 0.05           # [m] join when |p - p_plan| exceeds this ...
  velocity: 0.2            # [m/s] ... or |v - v_plan| this
  accel: 12.0              # [m/s^2] peak acceleration of the join beyond the plan's
  jerk: 60.0               # [m/s^3] peak jerk of the join beyond the plan's
  max_tilt: 55.0           # [deg] the joined reference's tilt (where the plan tilts more: the plan's)
  overshoot: 0.01          # [m] the join may pass the plan by this much
  accel_stray: 0.25        # [m] the vehicle's acceleration error is carried into the join (halved, twice, else left
                           # out) only while that makes it stray no more than this farther from the plan than without
  min_time: 0.3            # [s]
  max_time: 4.0            # [s]
  after_gap: 0.05          # [s] no command for this long (a starved tracker): join the same plan again if off it
guard:                     # divergence guard: errors growing beyond these for `time` -> brake to a hover,
  enabled: true            # resume only on a fresh plan starting near the vehicle (heartbeat guard=...)
  position: 0.4            # [m] |p - p_ref|
  velocity: 1.0            # [m/s] |v - v_ref|
  attitude: 40.0           # [deg] attitude error angle
  time: 0.2                # [s] how long the excess must last (and not shrink)
  hard_factor: 2.0         # an excess above this many times a bound trips after `time` even if shrinking
  max_tilt: 85.0           # [deg] the vehicle tilted beyond this (plans stay within vehicle.yaml limits.tilt_max) ...
  tilt_time: 0.03          # [s] ... for this long trips at once
  resume:
    position: 0.3          # [m] a fresh plan must start this near the vehicle ...
    velocity: 0.5          # [m/s] ... and this near its velocity
supervisor:
  # horizon: 0.4           # [s] coverage needed for tracking; default: mpc.horizon * mpc.dt
  heartbeat_timeout: 1.0   # [s] planner silence tolerated while tracking (> planner heartbeat period + a slow plan)
  brake:
    decel: 4.0             # [m/s^2]
    min_time: 0.5          # [s]
    diverged_decel: 8.0    # [m/s^2] peak deceleration of the brake after the divergence guard tripped
delay:                     # the cycle's time and its command's expected application time (tn-tracker)
  clock_extrapolation: 0.1 # [s wall] SITL: extrapolate the newest tn/clock sample by its age, at most this
  clock_allowance: 0.02    # [s wall] ... and at most this beyond its own transit delay (else the sim stalled)
  command_latency: 0.0005  # [s] added to the measured compute + transport time (the driver's 1 kHz step)
  smoothing: 0.1           # weight of a new measurement in the running averages
