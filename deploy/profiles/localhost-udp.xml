<?xml version="1.0" encoding="UTF-8"?>
<!--
  sprayplan's localhost-only profile for looking at the wire: every byte between the participants
  of one host goes over UDPv4 on 127.0.0.1, where `tcpdump -i lo` or Wireshark sees it (the
  DDS-Security tests capture it to show that no workpiece byte travels in the clear,
  tests/test_security.cpp). Today localhost.xml has no shared memory either (its comment says
  why); this file keeps that guarantee for a capture whatever localhost.xml becomes. No
  multicast, unicast discovery on 127.0.0.1, 32 participants per host.
  `sprayplan coordinator|worker|serve|submit|jobs|cancel ... --profile deploy/profiles/localhost-udp.xml`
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
