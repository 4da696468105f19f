<?xml version="1.0" encoding="UTF-8"?>
<!-- objsearch's ROS 2 test stack: every DDS participant on the loopback only. One UDPv4 transport
     whitelisting 127.0.0.1 and the builtin transports (UDP on every interface, shared memory) off:
     discovery's multicast then joins on lo alone and every socket binds 127.0.0.1
     (tests/integration/test_ros2.py checks /proc/net/udp). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>objsearch_loopback_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="objsearch_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>objsearch_loopback_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
