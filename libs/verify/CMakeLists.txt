# tn::verify — the independent trajectory verifier (knows nothing of the optimiser).
tn_add_library(verify
  SOURCES src/verify.cpp
  PUBLIC_DEPS tn::trajectory tn::map tn::core)
