# tn::transport — the only library that includes Fast DDS headers: participant, typed
# publishers/subscribers over the generated tn_msgs types, QoS profiles, shutdown handling and
# message converters. Profiles: config/dds/threadneedle.xml (+ threadneedle-shm.xml for tests).
tn_add_library(transport
  SOURCES src/topics.cpp src/msgs.cpp src/participant.cpp src/pubsub.cpp src/shutdown.cpp
          src/trajectory_msg.cpp src/validate.cpp src/sensor_msgs.cpp
          src/map_msgs.cpp src/spy.cpp src/shm_files.cpp
  PUBLIC_DEPS tn::core tn::map tn::trajectory tn::msgs fastrtps fastcdr)
