# tn::node — what the daemons share around their library cores: sd_notify READY / WATCHDOG /
# STOPPING (libsystemd when found), the debug stall hook, the fatal error line, config paths.
# No DDS (the daemons' participants come from tn::transport).
tn_add_library(node
  SOURCES src/daemon.cpp
  PUBLIC_DEPS tn::core)
if(TARGET PkgConfig::SYSTEMD)
  target_link_libraries(tn_node PRIVATE PkgConfig::SYSTEMD)
  target_compile_definitions(tn_node PRIVATE TN_HAVE_SYSTEMD=1)
else()
  target_compile_definitions(tn_node PRIVATE TN_HAVE_SYSTEMD=0)
endif()
