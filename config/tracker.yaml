# tn-tracker: Supervisor + on-manifold MPC. Every key is optional (defaults and bounds in
# libs/control/include/tn/control/{tracker_core,mpc,supervisor}.hpp); unknown keys are rejected.
rate: 100.0                # [Hz] control cycles per second of the tn clock (the sim clock in SITL)
odometry_timeout: 0.05     # [s] older odometry: no command (the flight controller's failsafe takes over)
imu_timeout: 0.05          # [s] older IMU: heartbeat DEGRADED
predict_odometry: true     # propagate the odometry position to the cycle time with its velocity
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
  limits:
    position_error: 1.0    # [m] cap of the error fed to the QP
    velocity_error: 3.0    # [m/s]
  yaw:
    mode: constant         # tangent | constant (the body is symmetric about its thrust axis and the
                           # LiDAR sees 360 deg: a fixed heading avoids yaw flips when a plan reverses)
    v_min: 0.3             # [m/s]
  qp:
    max_iterations: 50
supervisor:
  # horizon: 0.4           # [s] coverage needed for tracking; default: mpc.horizon * mpc.dt
  heartbeat_timeout: 1.0   # [s] planner silence tolerated while tracking (> planner heartbeat period + a slow plan)
  brake:
    decel: 4.0             # [m/s^2]
    min_time: 0.5          # [s]
