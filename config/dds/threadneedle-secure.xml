<?xml version="1.0" encoding="UTF-8"?>
<!-- threadneedle DDS profiles with DDS Security (the systemd deployment's default): the transports
     and QoS of threadneedle.xml, plus Fast DDS's builtin security plugins — PKI-DH authentication,
     Access-Permissions (signed governance and per-identity permissions), AES-GCM-GMAC encryption.
     The credentials come from scripts/make_certs.sh. Relative file:// URIs below are resolved by
     tn::transport against the security directory ($TN_DDS_SECURITY_DIR, default: security/ next to
     this file); each participant adds its own identity there: <id>.pem, <id>.key and
     <id>.permissions.smime, <id> = $TN_DDS_IDENTITY or the participant's identity (tn-driver,
     tn-mapper, tn-planner, tn-tracker; tn-spy for `tn spy`, `tn record`, `tn fly`'s watcher; tn-gcs
     for `tn mission send`). A missing credential is an error naming the file.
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
      <transport_descriptor>
        <!-- 4 MiB socket buffers (= net.core.rmem_max/wmem_max here) so MiB samples are not dropped. -->
        <transport_id>tn_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="tn_participant">
      <rtps>
        <name>threadneedle</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>tn_shm</transport_id>
          <transport_id>tn_udp</transport_id>
        </userTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.identity_ca</name><value>file://ca.pem</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.permissions_ca</name><value>file://ca.pem</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.governance</name><value>file://governance.smime</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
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
