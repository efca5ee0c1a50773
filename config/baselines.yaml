# Settings of the Table I comparison methods (tn plan/bench --method han), read through
# `baselines: baselines.yaml` in planner.yaml. Units: SI. Unknown keys are rejected.
#
# han: Han et al., "FAST-Racing" (RA-L 2021) as their public code runs it
# (github.com/ZJU-FAST-Lab/Fast-Racing; paths relative to src/plan_manage/ unless named otherwise).
# The pipeline (libs/planner/src/baseline_han.cpp): A* over the whole route on the HRM inflated by
# path_clearance -> corner and line removal (path_searching/src/jps_planner/jps_planner.cpp:410-417)
# -> resampled at every grid cell (jps_planner.cpp:418, samplePath) -> corridor loop
# (MinCoPlan_CPU.cpp:44-83) -> one SE(3) MINCO solve over all corridors (MinCoPlan_CPU.cpp:117-124)
# -> our verifier, the same as MR-search's, alone decides success.
han:
  # [m] of the path's samples (grid-cell centres) from obstacle points; 0 -> h + verify.safety_margin
  # (0.08 + 0.04 = 0.12 m: the body fits edge-on) -> ceil(0.12 / 0.08 - 1/2) = 1 cell of inflation.
  # Han's own grid is not inflated (path_searching/include/jps_collision/map_util.h:110,
  # expand_size = 0); their worlds' gaps admit the body at any attitude, ours do not.
  path_clearance: 0.0
  resample_step_cells: 0.2   # 0.02 m steps on the 0.1 m grid: jps_planner.cpp:130 with launch/zhangjiajie.launch:39
  max_seed_length: 4.0       # [m] farthest visible sample <= 4 m: MinCoPlan_CPU.cpp:48
  next_seed_fraction: 0.8    # next seed at (1 i + 4 j) / 5: MinCoPlan_CPU.cpp:81
  box_half_extents: [4.0, 4.0, 2.5]  # [m] PolyhedronBox: misc/zhangjiajie_params.yaml:10, used at MinCoPlan_CPU.cpp:39-41
  floor_ceiling: true        # z >= floor, z <= ceiling planes (here the map's bounds): MinCoPlan_CPU.cpp:85-91
  optim:
    default_pieces_per_corridor: 1   # gridRes = INFINITY (MinCoPlan_CPU.cpp:117) -> one interval per polytope (se3gcopter_cpu.hpp:1020-1021)
    samples_per_piece: 48            # QdIntervals: misc/zhangjiajie_params.yaml:13, se3gcopter_cpu.hpp:1127
    max_penalty_escalations: 0       # one L-BFGS run: se3gcopter_cpu.hpp:1249
    initial_speed_fraction: 1.0      # initial durations distance / min(v_max, 10): se3gcopter_cpu.hpp:1209
    lbfgs:
      relative_cost_tolerance: 1.0e-6  # OptRelTol: misc/zhangjiajie_params.yaml:24; past = 3: se3gcopter_cpu.hpp:1244, 1247
      gradient_tolerance: 1.0e-16      # se3gcopter_cpu.hpp:1245
      memory: 64                       # se3gcopter_cpu.hpp:1243 has 128; 64 is our solver's largest
      max_iterations: 100000           # no cap in Han's code (lbfgs defaults); our solver's largest; the plan's timeout bounds it
    # Not Han's: our optimiser minimises snap (Han's jerk) with its own penalty scaling, so Han's
    # Rho/PenaltyPVTB (zhangjiajie_params.yaml:11, 22) do not transfer. These are MR-search's
    # whole-route refinement weights (planner.yaml optim_refine), tuned against the same verifier;
    # the limits are the vehicle's (vehicle.yaml), as for MR-search.
    limit_margin_rel: 0.03
    weights: {time: 262144, corridor: 1.28e7, velocity: 1.28e6, acceleration: 1.28e6, jerk: 1.28e5, thrust: 1.28e6, body_rate: 1.28e6}

# liu: Liu et al., "Search-based Motion Planning for Aggressive Flight in SE(3)" (RA-L 2018) after
# their code (github.com/sikang/mpl_ros; paths relative to mpl_test_node/): motion-primitive
# lattice, weighted A*, body ellipsoid under the flatness attitude checked along every primitive
# (libs/planner/src/baseline_liu.cpp). 2D first (the Office run, launch/ellipsoid_planner_node/
# test.launch:42 use_3d false), the 3D lattice behind a node budget when 2D fails.
liu:
  control: jerk              # jerk inputs, state p, v, a (use_acc true, use_jrk false): test.launch:44-45
  # Not Liu's: a chain of constant-jerk primitives has a jerk jump at every joint, which our
  # verifier (the same as MR-search's) rejects; the found chain is returned jerk-continuous (each
  # primitive -> the degree-7 piece between its end states, junction jerk = mean of the inputs),
  # re-checked for collision and limits like the primitives.
  smooth_jerk: true
  dt: 0.2                    # [s] test.launch:3, 36
  u_max: 60.0                # per horizontal axis: test.launch:39
  u_max_z: 60.0              # 3D only; Liu's node default 1.0 (ellipsoid_planner_node.cpp:57) is for flat worlds
  levels: 2                  # input levels each side of 0 per axis (num): test.launch:46
  w: 10000.0                 # time weight: test.launch:47
  epsilon: 2.0               # weighted A*: test.launch:48
  goal_tolerance: 2.0        # [m] goal region: ellipsoid_planner_node.cpp:74
  goal_speed_tolerance: 2.0  # [m/s] ellipsoid_planner_node.cpp:74
  max_closing: 10.0          # [s] ours: the piece from the goal region to rest at the goal
  check_step: 0.04           # [m] ours (theirs ~ one radius, mpl_external_planner/.../ellipsoid_util.h:69)
  max_expansions_2d: 100000  # Liu: none (max_num -1, test.launch:4); ours bounds a closed bay (Office: 28.7k)
  use_3d_fallback: true
  max_expansions_3d: 5000    # 125 inputs per node: ~1 ms per expansion here
