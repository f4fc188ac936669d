<?xml version="1.0" encoding="UTF-8"?>
<!--
  sprayplan's Fast DDS 2.9 profile for a cell with a discovery server: every coordinator and
  worker is a CLIENT of one server, so discovery needs neither multicast nor a list of peers
  (networks that block multicast, cells of many PCs, routed networks).

  Run the server on one PC of the cell (the fastdds-tools package), directly, not through the
  `fastdds discovery` wrapper (SIGTERM to the wrapper orphans the server):
      /usr/bin/fast-discovery-server -i 0 -l 192.168.10.1 -p 11811
  Server id 0 has the GUID prefix 44.53.00.5f.45.50.52.4f.53.49.4d.41 (id n: the third octet
  is n in hex). Put the server's address and port below (install as
  /etc/sprayplan/discovery-server.xml). Firewalls: UDP 11811 to the server, and the DDS ports of
  the domain between the PCs (deploy/README.md).
  UDPv4 only, also between the processes of one PC: no shared memory, as in lan.xml.
  The lease (2 s, announced every 0.5 s) is set again in code from the lease option.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>sprayplan_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="sprayplan_participant">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>sprayplan_udp</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator>
                    <udpv4>
                      <address>192.168.10.1</address>
                      <port>11811</port>
                    </udpv4>
                  </locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
            <leaseDuration>
              <sec>2</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
