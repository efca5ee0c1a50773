# MR-search planner options (tn plan, tn-planner). Units: SI. Absent keys keep the documented
# defaults of the options structs (libs/*/include/tn/*/...); unknown keys are rejected.
# The pipeline (libs/planner/include/tn/planner/planner.hpp): decompose -> search -> blocks (SE(3))
# -> chunks (R3) -> refine (joint) -> verify. Retry ladders are the bounded lists below.
method: mr                # mr | han | r3
timeout: 60.0             # [s] deadline of one plan, honoured by every stage
lqmt:
  rho: 100.0              # [m^2/s^8] time weight of the global LQMT trajectory
map:
  lrm_resolution: 0.0     # [m] 0 -> body radius r
  hrm_resolution: 0.0     # [m] 0 -> body half-height h
  inflation_cells: 1
verify:
  safety_margin: 0.04     # [m] >= covering radius of the obstacle cloud (5 cm sampling -> 3.75 cm)

# --- decompose
segment_pad: 0.5          # [m] padding of colliding runs into free space of both inflated maps
guide_start_order: 2      # the LQMT guide starts with the start's v and a, not its jerk (a braking replan's tens of
                          # m/s^3 swung the guide metres off the way); the sub-problems start at the full state
search_raw_fallback: true # both searches exhaust the window: once more on the raw (uninflated) HRM

# --- search
search:
  mode: parallel          # parallel | interleaved
  lrs_max_expansions: 200000
  hrs_max_expansions: 2000000
  window_margin: 1.0      # [m]
  batch_expansions: 256
  wall_cap: 1.0           # [s] safety net only
search_window_retries: 3  # a window both searches exhaust is grown this often ...
search_window_growth: 3.0 # ... by this factor

# --- blocks (SE(3) sub-problems)
line_seed_range: 0.0      # [m] d_c of the line seed; 0 -> 2 r
min_line_seed: 0.6        # [m] shortest line seed
se3_seed_lengths: [0.4, 0.9]  # [m] line-seed lengths tried when the first seeds fail ...
se3_blocked_seed: true    # ... then a seed through the waypoints where the sphere does not fit
corridor_margin: 0.0      # [m] corridor planes keep verify.safety_margin + this from every obstacle point
nominal_speed: 0.0        # [m/s] initial-guess speed; 0 -> v_max / 2
run_up_accel: 4.0         # [m/s^2] block end-speed reference v^2 = 2 a d from the room before/after a gap
se3_approach: 0.8         # [m] path kept in an SE(3) block on each side of a narrow place
se3_attempts:             # solver ladder of a block: pieces per corridor, scale of the end-state pull
  - {pieces: 2, end_weight_scale: 1}
  - {pieces: 3, end_weight_scale: 100}
  - {pieces: 1, end_weight_scale: 10}
optim_se3:
  # A block only has to be feasible and joinable: the refinement makes it fast. A feasible result
  # after the iteration cap is accepted (it is verified like any other).
  lbfgs: {max_iterations: 100}
  samples_per_piece: 16  # penalty samples per piece (the acceptance check samples 64 per piece); 8 -> 16: online
                         # replays of failed SE(3) attempts 1 -> 7 of 25 solved (with guide_start_order 2), tn bench unchanged
  # The time weight must dominate snap energy for a tilted pass (else the optimum is a slow wind-up
  # loop before each gap) and the penalties must dominate time (else it cuts corners).
  weights: {time: 16384, corridor: 1.28e7, velocity: 1.28e6, acceleration: 1.28e6, jerk: 1.28e5, thrust: 1.28e6, body_rate: 1.28e6,
            free_end: 1000, free_end_acc: 100, free_end_jerk: 10}  # [1/s], per unit violation x s; free_end*: pull of the free end v to the path direction, a and j to 0

# --- chunks (R3 sub-problems)
r3_attempts:              # solver ladder of a chunk: longest leg of its corridor chain, pieces per leg
  - {max_leg: 3.0, pieces: 1}
  - {max_leg: 3.0, pieces: 2}
  - {max_leg: 1.0, pieces: 1}
optim_r3:
  samples_per_piece: 8   # (forest courses: 3x less R3 time than 2 pieces x 16 samples, same success)
  weights: {time: 16384}

# --- refine (joint optimisation of the stitched trajectory; the one repair stage)
refine: true
optim_refine:
  default_pieces_per_corridor: 1   # one piece per corridor of the stitched trajectory
  lbfgs: {max_iterations: 300}
  samples_per_piece: 8
  check: {limit_tolerance_rel: 0.005}  # within the verifier's 1 %: an accepted refinement passes it
  limit_margin_rel: 0.03   # the penalties aim 3 % inside the limits (limits peak between penalty samples)
  # A time weight 16x the blocks': near the limits where the corridors allow (Office 19.6 s -> 5.6 s).
  weights: {time: 262144, corridor: 1.28e7, velocity: 1.28e6, acceleration: 1.28e6, jerk: 1.28e5, thrust: 1.28e6, body_rate: 1.28e6, progress: 1.28e6}

# --- baselines
max_leg: 3.0              # [m] longest straight leg of the baselines' corridor chains
baselines: baselines.yaml # Han et al.'s settings (tn/planner/baselines.hpp), with the lines of their code
