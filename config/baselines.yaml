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
