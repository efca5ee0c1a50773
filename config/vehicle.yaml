# The vehicle: the one definition of the body and its limits, read by every daemon and tool.
# Units: SI. Frames: body FLU. Thrust is collective and per unit mass (an acceleration).
body:
  radius: 0.25        # r [m]: largest half-axis; sphere radius for R3 planning, LRM voxel size
  half_height: 0.08   # h [m]: half-height of the body ellipsoid; HRM voxel size
mass: 1.5             # [kg]
inertia: [0.012, 0.012, 0.02]   # diagonal, FLU [kg m^2]
limits:
  v_max: 6.0          # [m/s]
  a_max: 20.0         # [m/s^2]
  j_max: 100.0        # [m/s^3]
  thrust_min: 4.905   # [m/s^2] 0.5 g
  thrust_max: 29.43   # [m/s^2] 3 g: thrust-to-weight 3
  body_rate_max: 8.0  # [rad/s] per axis
  tilt_max: 75.0      # [deg] thrust axis from the vertical, for plans (tracker.yaml guard.max_tilt lies above)
dynamics:
  motor_time_constant: 0.03  # first-order thrust lag [s]
  drag: 0.1                  # linear drag coefficient [1/s]
