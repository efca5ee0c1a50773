# MR-search planner options (tn plan, tn-planner). Units: SI. Absent keys keep the documented
# defaults of the options structs (libs/*/include/tn/*/...); unknown keys are rejected.
method: mr                # mr | han | r3
segment_pad: 0.5          # [m] padding of colliding runs into LRM-free space
line_seed_range: 0.0      # [m] d_c of the line seed; 0 -> 2 r
min_line_seed: 0.6        # [m] shortest line seed
corridor_margin: 0.0       # [m] corridor planes keep verify.safety_margin + this from every obstacle point
nominal_speed: 0.0        # [m/s] initial-guess speed; 0 -> v_max / 2
max_leg: 3.0              # [m] longest straight leg of an R3 corridor chain
run_up_accel: 4.0         # [m/s^2] SE(3) end-speed reference v^2 = 2 a d from the room before/after a gap
se3_approach: 0.8         # [m] path kept in an SE(3) block on each side of a narrow place
timeout: 60.0             # [s] safety net for one plan
lqmt:
  rho: 100.0              # [m^2/s^8] time weight of the global LQMT trajectory
map:
  lrm_resolution: 0.0     # [m] 0 -> body radius r
  hrm_resolution: 0.0     # [m] 0 -> body half-height h
  inflation_cells: 1
search:
  mode: parallel          # parallel | interleaved
  lrs_max_expansions: 200000
  hrs_max_expansions: 2000000
  window_margin: 1.0      # [m]
  batch_expansions: 256
  wall_cap: 1.0           # [s] safety net only
verify:
  safety_margin: 0.04     # [m] >= covering radius of the obstacle cloud (5 cm sampling -> 3.75 cm)
optim_se3:
  default_pieces_per_corridor: 2   # first attempt; the planner retries with 3 and 1
  # A feasible result after 100 iterations is accepted (it is verified like any other); more
  # iterations shorten a block by a few per cent at 3-4x the time.
  lbfgs: {max_iterations: 100}
  samples_per_piece: 8   # penalty samples per piece (the acceptance check samples 64 per piece)
  # Cost scale: the time weight must dominate snap energy for a tilted pass (else the optimum is a
  # slow wind-up loop before each gap) and the penalties must dominate time (else it cuts corners).
  weights: {time: 16384, corridor: 1.28e7, velocity: 1.28e6, acceleration: 1.28e6, jerk: 1.28e5, thrust: 1.28e6, body_rate: 1.28e6,
            free_end: 1000, free_end_acc: 100, free_end_jerk: 10}  # [1/s], per unit violation x s; free_end*: pull of the free end v to the path direction, a and j to 0
optim_r3:
  default_pieces_per_corridor: 1   # first attempt; the planner retries with 2, then legs of <= 1 m
  samples_per_piece: 8   # (forest courses: 3x less R3 time than 2 pieces x 16 samples, same success)
