<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The stack's default Fast DDS transports: the graph is reachable from this host only.
  UDPv4 restricted to the loopback interface, plus shared memory; Fast DDS's builtin transports
  (UDPv4 on every interface) are off. Selected by scripts/env.sh (USV_TRANSPORT=loopback, the
  default) and by every node at start when FASTRTPS_DEFAULT_PROFILES_FILE is unset.
  What is and is not protected: docs/security.md.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>usv_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>usv_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="usv_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>usv_udp_loopback</transport_id>
        <transport_id>usv_shm</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <!-- Reliable writers announce what they have sent (heartbeat) every 100 ms instead of Fast DDS's
       3 s, so a writer that waits for its readers' acknowledgements (the plant at the end of a
       run, until the recorder has everything) waits ~0.1 s, not 3 s. -->
  <data_writer profile_name="usv_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
