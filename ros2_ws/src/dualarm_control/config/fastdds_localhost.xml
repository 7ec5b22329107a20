<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS (2.14, ROS 2 Jazzy) profile: the cell's graph over UDP on the loopback only, no
  shared memory. The starter (dualarm_control/starter/dds_environment.py) and
  scripts/env.sh load it with FASTRTPS_DEFAULT_PROFILES_FILE and
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT.

  Why not ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: rmw_fastrtps (Jazzy, participant.cpp)
  then appends its own shared-memory transport and an unrestricted UDPv4 transport to
  whatever this file says, so the graph uses shared memory whatever is configured
  (FASTDDS_BUILTIN_TRANSPORTS included). Shared memory stalls every writer of a topic when
  a reader's process is SIGKILLed (Fast-DDS issue 5053). Its UDP sockets are bound to
  0.0.0.0, so another machine that names this one as a static peer joins the graph too.
  Under SYSTEM_DEFAULT rmw_fastrtps leaves the participant as this profile makes it.

  What this profile makes: one UDPv4 transport allowed on 127.0.0.1 only (every socket is
  bound to 127.0.0.1: nothing from another machine reaches it, nothing leaves), no
  built-in transports (no shared memory, whatever FASTDDS_BUILTIN_TRANSPORTS says), no
  multicast (an explicit unicast metatraffic locator), and discovery by unicast to the
  ports of this ROS_DOMAIN_ID on 127.0.0.1 for up to 32 participants (the graph has 5-8).
  A graph on another domain id listens on other ports and never hears it.
  Measured: README, "DDS transport".
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>dualarm_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaces>
        <allowlist>
          <interface name="127.0.0.1"/>
        </allowlist>
      </interfaces>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="dualarm_localhost_udp" is_default_profile="true">
    <rtps>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports>
        <transport_id>dualarm_udp_loopback</transport_id>
      </userTransports>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
</profiles>
