# tn::control — the trajectory tracker's maths: a dense QP solver, the on-manifold MPC and the
# failsafe supervisor. Pure library (no DDS); the tn-tracker daemon wires it up.
tn_add_library(control
  SOURCES src/qp.cpp src/mpc.cpp src/supervisor.cpp src/join.cpp src/guard.cpp src/predictor.cpp src/delay.cpp
          src/tracker_core.cpp src/tracker_node.cpp
  PUBLIC_DEPS tn::trajectory tn::core Eigen3::Eigen)
