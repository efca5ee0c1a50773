# tn::sitl — SITL flight orchestration for `tn fly`; so far the process supervisor (also the
# integration tests' ChildProcess).
tn_add_library(sitl
  SOURCES src/process.cpp
  PUBLIC_DEPS tn::core)
