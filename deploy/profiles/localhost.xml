<?xml version="1.0" encoding="UTF-8"?>
<!--
  sprayplan's localhost-only Fast DDS 2.9 profile: tests and single-PC runs
  (`sprayplan coordinator` and `sprayplan worker` without a profile option). Compiled into the binary at
  build time and loaded with load_XML_profiles_string(): no file is looked up at run time.

  Nothing leaves the host, multicast included:
  - the built-in transports are off (with them, discovery multicasts to 239.255.0.1 on the
    network interface, and shared memory is on); only a UDPv4 transport restricted to 127.0.0.1
    remains;
  - discovery is unicast: metatraffic on 127.0.0.1 only, initial peers 127.0.0.1 (no multicast
    locator is created when a unicast metatraffic list is given);
  - user data uses the transport's default unicast locators: UDP on the whitelisted 127.0.0.1.

  No shared memory: with Fast DDS 2.9's SHM transport, a process that outlives a SIGKILLed peer
  keeps writing to the peer's shared-memory port by its number, and when the peer is restarted
  (the same participant id, so the same port number) it recreates that port as a new segment:
  the survivor goes on writing into the old, unlinked one and is never heard again. It happens
  whenever the killed process's port listener was busy at the kill (its watchdog then never
  marks the port broken); `fastdds shm clean` cannot help, it is what unlinks the port. A
  service restarted after kill -9 then never saw its live workers (the Service test, about one
  run in five under load; DdsTransport.ACoordinatorRestartedAfterAKill... every time), and
  (issue 9's red team) a worker replaced after a kill never got a task. The kernel delivers a
  UDP datagram to whoever has the port now, and on loopback UDP with 4 MB socket buffers is as
  fast as shared memory for these samples (bench_dds_transport, deploy/README.md).

  maxInitialPeersRange: with unicast discovery a participant announces itself to the ports of
  participant ids 0 .. range-1 on 127.0.0.1; the default (4) reaches only 4 participants of a
  host. 32 lets a coordinator and dozens of workers on one PC find each other.

  Sizes for samples of tens of MB (a patch task, a job's workpiece): see deploy/README.md.
  The lease (2 s, announced every 0.5 s) is set again in code from DdsOptions::lease_s.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>sprayplan_udp_loopback</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="sprayplan_participant">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>sprayplan_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>2</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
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
</dds>
