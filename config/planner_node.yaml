# tn-planner daemon settings. The planner ALGORITHM options are in config/planner.yaml
# (planner_config, or --planner); the body and limits in config/vehicle.yaml. Units: SI.
planner_config: config/planner.yaml
mission: config/missions/maze3.yaml   # "" -> wait for a mission on tn/mission (which always replaces it)
clock: sim               # sim: time from tn/clock (SITL); system: the system clock (on the drone)
loop_rate: 100           # [Hz] polling of map / odometry and the replan decision
heartbeat_period: 0.2    # [s] tn clock (sent between plans by the planning thread)
receding:
  horizon: 15.0          # [m] local goal at most this far (paper: 15 m); also clipped to the map window
  replan_distance: 1.0   # [m] replan after the vehicle moved this far since the last plan
  planning_latency: 0.05 # [s] expected latency: a replan starts at the committed state at now + this
  adapt_latency: true    # raise it to latency_factor x the measured latency (EMA), up to max_latency
  latency_factor: 1.5
  max_latency: 1.0       # [s] (a plan finished after its start time is not published)
  max_plan_age: 1.0      # [s] replan at least this often while the plan does not end at the waypoint
  retry_period: 0.25     # [s] wait after a failed plan (the committed plan is kept)
  failure_shrink: 0.6    # the next local goal is this much nearer after a failure
  min_reach_fraction: 0.1
  goal_step: 0.1         # [m] pull-back step of the local goal along the way
  goal_search_radius: 1.0  # [m] sideways search for a free local goal
  goal_clearance: 0.05   # [m] beyond r + verifier margin + cell covering radius
  min_goal_distance: 0.3 # [m]
  window_margin: 0.3     # [m] local goal keeps r + this from the map window's faces
  goal_lattice_step: 0.25 # [m] lattice search for the local goal making most progress when the straight way is blocked
  retreat_after: 8       # failed attempts in a row at rest before the next goal backs off (0 = never)
  retreat: 1.0           # [m] how far back (away from the waypoint, in known free space)
  approach: 1.5          # [m] after an SE(3) failure, next stop this far before the narrow place, straight back along the way through it (0 = off)
  early_line_up: false   # ... also while still farther than approach + 0.5 m before the gap, not only when about to stop
  gap_beyond_wall: true  # no admissible goal makes progress, a wall blocks the way within 4 m: line up on the axis of the
                         # nearest gap the known free space leads through past it (however far aside), committed as a gap pass
  gap_before_goal: true  # ... also when the best admissible goal lies before that wall (not past it)
  pass_on_arrival: true  # the plan through starts before the vehicle comes to rest at the standoff:
  arrival_radius: 0.5    # [m] ... within this of the standoff
  arrival_speed: 1.5     # [m/s] ... below this speed
  pass_early: true       # on the way to that standoff, plan through from the moving state once a goal behind the gap on its axis is admissible
  pass_swing: 0.6        # [m] a pass plan swinging off the gap axis (before the gap) by more than this beyond its start is not committed
  pass_backtrack: 0.3    # [m] ... or going back along the axis before the gap by more than this (a wind-up)
  pass_tube_radius: 0.5  # [m] the plan through may sweep unknown space this near the gap's axis behind its wall (its centre stays in known space; 0 = off)
  pass_tube_length: 1.5  # [m] ... up to this far behind the wall
  no_return: 3.0         # [s] after a gap pass, no plan (other than a recovery) back through that gap
  look_through: 1.0      # [s] at a gap pass's standoff, wait this long for a goal behind the gap to be known
  gap_retry_after: 5.0   # [s] a gap whose pass was given up is lined up with again after this long (0 = never)
  max_path_stretch: 2.5  # a new plan whose path is longer than this x its straight distance + 2 m is not committed while the committed plan is safe (0 = off)
  hold_through_gaps: true # no distance/age replans while the committed plan still has a gap ahead ...
  hold_past_gap: 0.6     # [m] ... until this far past its last SE(3) instant where the body sphere does not fit (0: the last SE(3) piece's end)
  unsafe_tolerance: 0.015 # [m] the committed plan turns unsafe in a new map only within the verifier's margin minus this of a point
  safe_stop: true        # committed plan unsafe in a new map and the replan failed: publish a verified stop instead
  off_plan: 0.5          # [m] vehicle this far from its committed plan (failsafe brake, guard stop): replan from it
  off_plan_velocity: 0.0 # [m/s] ... or this far from the plan's velocity (0 = off: a join after a restart is 1 m/s off by design)
  standoff: 1.0          # [m] a local goal pulled back (obstacle or unknown ahead) is pulled back this much more:
                         # room to run up to a gap (SE(3) plans from rest right before a wall rarely converge)
  stop_speed: 0.3        # [m/s] goal reached below this speed
  frontier_points: true  # unknown cells next to free ones are obstacles for corridors and verifier
  verify_cell_margin: false  # raise the verifier margin to the HRM covering radius (see receding.hpp)
realtime:
  enabled: false         # SCHED_FIFO for the planning (and search) threads; needs CAP_SYS_NICE
  priority: 60           # tracker 80 > driver 70 > planner 60 > mapper 50
dds:
  name: tn-planner
