# tn::node — what the daemons share around their library cores: the application object (arguments,
# config and vehicle, participant, heartbeat, signals, shutdown; tn/node/app.hpp), sd_notify READY /
# WATCHDOG / STOPPING (libsystemd when found), the debug stall hook, the fatal error line, config
# paths. DDS only through tn::transport.
tn_add_library(node
  SOURCES src/daemon.cpp src/app.cpp
  PUBLIC_DEPS tn::core tn::transport)
if(TARGET PkgConfig::SYSTEMD)
  target_link_libraries(tn_node PRIVATE PkgConfig::SYSTEMD)
  target_compile_definitions(tn_node PRIVATE TN_HAVE_SYSTEMD=1)
else()
  target_compile_definitions(tn_node PRIVATE TN_HAVE_SYSTEMD=0)
endif()
