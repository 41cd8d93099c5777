<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Opt-in: the graph on every network of this host (USV_TRANSPORT=network before
  `source scripts/env.sh`). UDPv4 on every interface, plus shared memory. Anyone who can reach
  one of this host's addresses can then discover the graph, read every topic, command the
  thrusters, inject faults and replace the map: there is no authentication. Every node logs a
  warning naming the interfaces it exposes. Use it only on a trusted network, and see
  docs/security.md for SROS2 (authentication, encryption, access control).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>usv_udp_all</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>usv_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="usv_network" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>usv_udp_all</transport_id>
        <transport_id>usv_shm</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <!-- as in fastdds_loopback.xml: a 100 ms heartbeat, so the plant's final wait for its readers'
       acknowledgements is short -->
  <data_writer profile_name="usv_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
