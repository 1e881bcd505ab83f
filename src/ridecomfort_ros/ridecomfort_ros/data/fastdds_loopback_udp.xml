<?xml version="1.0" encoding="UTF-8"?>
<!--
  RIDECOMFORT_DDS=loopback-udp: the loopback profile below without shared memory, for a process
  that may be killed (SIGKILL, the OOM killer): Fast DDS 2.14's shared-memory transport can hang
  a publisher for good in SharedMemManager::Port::regenerate_port() when a subscriber process
  dies with descriptors of its port in use (Fast-DDS issue 6485, open for 2.14.3; seen here with
  a SIGKILLed recorder). Over UDP on the loopback a dead peer costs only its lease. Otherwise as
  ridecomfort's default Fast DDS profile (Fast DDS 2.14, ROS 2 Jazzy rmw_fastrtps): every UDP
  socket bound to 127.0.0.1, shared memory for data between processes, discovery by unicast
  on the loopback only. ridecomfort_ros.transport.configure_transport() points
  FASTRTPS_DEFAULT_PROFILES_FILE (2.x) and FASTDDS_DEFAULT_PROFILES_FILE (3.x) here and sets
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT: under LOCALHOST, rmw_fastrtps would append its
  own UDPv4 transport without an allow-list to these transports, and that transport binds
  0.0.0.0 and every interface address. The range this profile gives is the same as LOCALHOST's
  (this host only), by construction: no multicast at all, and the only interface is 127.0.0.1.
  A multi-machine robot sets RIDECOMFORT_DDS=network (see ridecomfort_ros/transport.py).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <!-- UDPv4 on the loopback only: discovery, and data with peers without shared memory.
           The allow-list (Fast DDS 2.14's <interfaces>; <interfaceWhiteList> still works but
           is deprecated there) makes every input and output socket bind to 127.0.0.1. An
           initial peer without a port is tried on the ports of participants 0..31 of the
           domain: up to 32 processes per domain find each other (as under rmw's LOCALHOST). -->
      <transport_descriptor>
        <transport_id>ridecomfort_udpv4_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaces>
          <allowlist>
            <interface name="127.0.0.1"/>
          </allowlist>
        </interfaces>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="ridecomfort_loopback_udp" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>ridecomfort_udpv4_loopback</transport_id>
        </userTransports>
        <!-- No built-in SHM + UDPv4 (whose UDP listens on 0.0.0.0). -->
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <!-- Each participant announces itself every second, not every 3 s (Fast DDS's): a
               participant that missed another's first announcements (one started while the
               other was busy starting, as every node of a graph is) otherwise found it only at
               the next, 3 s later. `ridecomfort graph` started its road 3.7 s after the runner
               in 5 drives of 7, 1.6-1.8 s in the rest; with 1 s, 1.6-1.9 s in 7 of 7 (and its
               runner timed every drive: it had found the comfort node before the drive ended).
               The cost: a participant sends its announcement to the 32 initial peer ports
               every second instead of every 3 s, small datagrams on the loopback. -->
          <discovery_config>
            <leaseAnnouncement>
              <sec>1</sec>
            </leaseAnnouncement>
          </discovery_config>
          <!-- A unicast discovery locator given explicitly means Fast DDS creates no
               multicast one (239.255.0.1), so no socket is bound to the multicast group. -->
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <!-- Announce to the other participants of this host, by unicast. -->
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
    <!-- As in fastdds_loopback.xml: a reliable writer announces unacknowledged messages every
         100 ms (Fast DDS: 3 s), so that one a reader missed (a full socket buffer) comes again
         within about that. -->
    <data_writer profile_name="ridecomfort_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
