# tn-mapper: LiDAR scans + odometry -> sliding occupancy window -> tn/map. Units: SI.
# Unknown keys are rejected. The map resolutions default to the body (config/vehicle.yaml):
# HRM h = body.half_height, LRM r = body.radius.
occupancy:
  window_size: [24.0, 24.0, 5.0]   # [m] window edges, centred on the vehicle (+ window_offset)
  range_cap: 20.0                  # [m] returns beyond are no-return rays (cleared up to here)
  min_range: 0.3                   # [m] nearer returns are self-hits, ignored
  ray_early_stop_cells: 0          # 0: exact Amanatides-Woo clearing on every ray
  recenter_distance: 0.5           # [m] slide the window only when the vehicle moved this far
  surface_points: true             # send each occupied cell's mean return position (obstacle points
                                   # on the surface, not at cell centres up to h*sqrt(3)/2 away)
# T_body_sensor of the LiDAR: MUST equal the driver's `lidar.extrinsic` (sim) or the real mount.
lidar_extrinsic:
  translation: [0.0, 0.0, 0.05]    # [m] sensor origin in the body frame FLU (driver: [0, 0, 0.05])
  rpy: [0.0, 15.0, 0.0]            # [deg] sensor -> body roll, pitch, yaw (R = Rz Ry Rx); driver: [0, 15, 0]
odometry_buffer: 1.0     # [s] odometry history for interpolating the pose at a scan stamp
max_odometry_gap: 0.05   # [s] bracketing odometry samples farther apart: the scan is dropped
max_scan_wait: 0.2       # [s] a scan waits at most this (tn clock) for odometry past its stamp
publish_rate: 10.0       # [Hz] tn/map snapshots (tn clock), >= 5
imu_timeout: 0.2         # [s] IMU / odometry older than this: heartbeat DEGRADED
heartbeat_period: 0.5    # [s]
window_offset: [0.0, 0.0, 0.0]   # [m] window centre - vehicle position
start_free_radius: 0.6   # [m] with the first scan, unknown cells this near the body centre are free
                         # (the vehicle hovers there; the space right below the LiDAR is never seen)
body_free_radius: 0.3    # [m] with every scan, unknown cells this near the body centre are free (the
                         # vehicle is there: after a mapper restart it may stop where it cannot see)
clock: sim               # sim: time from tn/clock (SITL); system: the system clock (on the drone)
realtime:
  enabled: false         # SCHED_FIFO for the mapper thread (off by default; needs CAP_SYS_NICE)
  priority: 50           # tracker 80 > driver 70 > planner 60 > mapper 50
dds:
  name: tn-mapper
