<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com">
<!-- Fast DDS profile for localhost-only graphs (SECURITY.md): every transport bound to the loopback
     interface (UDPv4 on 127.0.0.1, shared memory). ./mrs selects it while ROS_AUTOMATIC_DISCOVERY_RANGE
     is LOCALHOST and no other profile is set; multi-machine graphs use Fast DDS defaults. -->
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>mrs_udp_localhost</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>mrs_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="mrs_localhost" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>mrs_shm</transport_id>
        <transport_id>mrs_udp_localhost</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
