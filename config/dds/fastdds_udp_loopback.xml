<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The project's DDS transport (liepc_guidance/ros/environment.py, docs/RELIABILITY.md
  "DDS transport"): UDPv4 on 127.0.0.1 only, no shared memory, no multicast.

  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST in rmw_fastrtps (Jazzy, 8.4) always adds Fast
  DDS's shared-memory transport. Its port health check (opening a peer's port sleeps
  port_wait_timeout, 333 ms, until the peer's listener answers) runs while the
  participant's send path is held: every publish of the process, `cmd` included, waited
  up to ~330 ms whenever a peer joined or its port was reopened. The nodes therefore
  run with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT and this profile, which keeps
  discovery and data on this machine like LOCALHOST: sockets bound to 127.0.0.1, peers
  found by unicast at 127.0.0.1 (participant ids 0..31, rmw's LOCALHOST range), no
  multicast locators. Peers in LOCALHOST mode (ros2 CLI, rviz) still talk to these nodes
  over UDP.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>liepc_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
      <!-- 4 MiB socket receive buffers (the kernel caps them at net.core.rmem_max; the
           default, rmem_default, is 208 KiB: about 100 datagrams, a tenth of a second of
           lockstep traffic). A reader descheduled for longer (the recorder on a loaded
           machine) lost datagrams there; a writer whose history had moved on could not
           resend them (docs/RELIABILITY.md "Recording under load"). -->
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="liepc_udp_loopback" is_default_profile="true">
    <rtps>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports>
        <transport_id>liepc_udp_loopback</transport_id>
      </userTransports>
      <builtin>
        <!-- Discovery announced every 0.5 s (Fast DDS: 3 s) after 10 initial ones 0.1 s
             apart (5): a participant whose first announcements were missed (a probe
             against a new bringup: 3 of 8 runs saw no /clock for 2.8 s) is found within
             0.5 s instead of 3 s (0 of 8 missed; the lockstep bench's probe, docs/
             RELIABILITY.md "DDS transport"). On 127.0.0.1 with 32 peer ports that is
             64 small datagrams a second per participant. -->
        <discovery_config>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          <initialAnnouncements>
            <count>10</count>
            <period><sec>0</sec><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
        <!-- A unicast metatraffic locator and no multicast one: no multicast discovery. -->
        <metatrafficUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </metatrafficUnicastLocatorList>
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
</profiles>
