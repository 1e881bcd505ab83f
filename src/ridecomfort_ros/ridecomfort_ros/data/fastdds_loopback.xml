<?xml version="1.0" encoding="UTF-8"?>
<!--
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
      <!-- Shared memory: data between processes of this host (Fast DDS picks it over UDP
           for a peer on the same host when both sides have it). A reading participant's port
           queues a descriptor per message until its receive thread takes it: Fast DDS's 512
           dropped the rest of a fast graph's block (200 samples of six streams and more reach
           the recorder at once) whenever that thread was not scheduled for the burst, and the
           reliable writer sent them again only at its next periodic heartbeat: drives stalled
           for 1.5 to 1.9 s, several times each (seen here, load 3). 16384 descriptors hold the
           road's whole lead of every stream (a port costs 20 bytes per descriptor); the
           writer's segment holds the messages not yet taken from the ports. A reader stopped
           during a burst got 2,000 of 2,000 messages, 5,080 of 6,000 (Fast DDS's sizes: 511),
           with a 4 MiB segment as with 16 MiB: four blocks of every stream. Fast DDS fills
           the segment when it makes it, so each process holds it in memory (16 MiB cost 16 MB
           and 12 ms of CPU more per participant than Fast DDS's 512 KiB; 4 MiB, 4 MB). -->
      <transport_descriptor>
        <transport_id>ridecomfort_shm</transport_id>
        <type>SHM</type>
        <segment_size>4194304</segment_size>
        <port_queue_capacity>16384</port_queue_capacity>
      </transport_descriptor>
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

    <participant profile_name="ridecomfort_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>ridecomfort_shm</transport_id>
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
    <!-- Every writer (rmw_fastrtps starts from the default profile and sets only the ROS QoS):
         a reliable writer with unacknowledged messages announces them every 100 ms instead of
         Fast DDS's 3 s, so that a message a reader missed (a port that overflowed anyway, an
         old port file reopened with the capacity it was made with) comes again within about
         that. A writer that keeps writing repairs sooner (each message can carry the
         announcement); the fast graph's road waits for the reports of consumers that wait
         for the repair, so nothing is written until it comes. -->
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
