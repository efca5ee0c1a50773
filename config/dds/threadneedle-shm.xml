<?xml version="1.0" encoding="UTF-8"?>
<!-- threadneedle DDS profiles for tests and single-host demos: shared memory only, no network
     needed; use a test-specific domain id so parallel runs do not cross.
     Loaded explicitly by tn::transport::Participant (DomainParticipantFactory::load_XML_profiles_file);
     a malformed file or a missing profile is an error, never a silent fallback to defaults.
     Profile names: participant "tn_participant"; per QoS class "<class>_writer" / "<class>_reader". -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <!-- 16 MiB segment: MiB-sized samples (1 MiB clouds, ~1-2 MiB maps) with several in flight;
             the default 512 KiB makes a 1 MiB sample take tens of ms. tmpfs pages are only used when touched. -->
        <transport_id>tn_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
        <port_queue_capacity>1024</port_queue_capacity>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="tn_participant">
      <rtps>
        <name>threadneedle-shm</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>tn_shm</transport_id>
        </userTransports>
      </rtps>
    </participant>

    <!-- Writer/reader QoS per topic class (tn::transport::QosClass). Keep identical in
         threadneedle.xml and threadneedle-shm.xml (tests/transport checks both against the same table).
         PREALLOCATED_WITH_REALLOC: our types are unbounded (sequences); payloads grow to the real size. -->
    <!-- state: mission, map, trajectory — a late joiner gets the latest sample -->
    <data_writer profile_name="tn_state_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>1</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>TRANSIENT_LOCAL</kind>
        </durability>
      </qos>
      <times>
        <!-- Heartbeat every 100 ms (default 3 s): quick repair of a lost sample or fragment. -->
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- state: mission, map, trajectory — a late joiner gets the latest sample -->
    <data_reader profile_name="tn_state_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>1</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>TRANSIENT_LOCAL</kind>
        </durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- sensor: lidar, imu, odometry, ground truth, clock — high rate, newest wins -->
    <data_writer profile_name="tn_sensor_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>8</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>BEST_EFFORT</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- sensor: lidar, imu, odometry, ground truth, clock — high rate, newest wins -->
    <data_reader profile_name="tn_sensor_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>8</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>BEST_EFFORT</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- command: control — only the newest command counts -->
    <data_writer profile_name="tn_command_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>1</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>BEST_EFFORT</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- command: control — only the newest command counts -->
    <data_reader profile_name="tn_command_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>1</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>BEST_EFFORT</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- event: planner status, heartbeat — every sample, no history for late joiners -->
    <data_writer profile_name="tn_event_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>32</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
      <times>
        <!-- Heartbeat every 100 ms (default 3 s): quick repair of a lost sample or fragment. -->
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- event: planner status, heartbeat — every sample, no history for late joiners -->
    <data_reader profile_name="tn_event_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>32</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
