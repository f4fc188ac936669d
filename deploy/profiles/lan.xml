<?xml version="1.0" encoding="UTF-8"?>
<!--
  sprayplan's Fast DDS 2.9 profile for a plant's cell network: a coordinator and workers on the
  cell PCs (install as /etc/sprayplan/lan.xml; `sprayplan worker/coordinator` with the profile
  option). Written for plants, not exercised by the tests (they never leave 127.0.0.1).

  - UDPv4 only, between PCs and between the processes of one PC. The built-in transports are
    off so that only this one exists (and its sizes apply). No shared memory: with Fast DDS 2.9
    a process restarted after a crash or kill -9 (systemd's Restart=on-failure) is never heard
    by the processes of its PC that outlived it (localhost.xml says why); over UDP it is.
  - Discovery: Fast DDS's simple discovery, multicast to 239.255.0.1 (TTL 1: it stays in the
    cell's subnet) plus unicast. Where the cell network blocks multicast, list the cell PCs as
    initial peers (block below) or use discovery-server.xml.
  - Restrict DDS to the cell network's interface (a PC with an office NIC too): uncomment the
    interfaceWhiteList and put this PC's address on the cell network in it.
  - Socket buffers of 4 MB: samples of tens of MB arrive as bursts of 64 KB fragments; the
    kernel caps the request at net.core.rmem_max / wmem_max, so raise those to 4194304 on every
    cell PC (deploy/README.md).
  - Domain ids: one per cell (0-232), given on the command line (the domain option; the systemd instance name).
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
        <TTL>1</TTL>
        <!-- Only the cell network's interface (this PC's address on it):
        <interfaceWhiteList>
          <address>192.168.10.11</address>
        </interfaceWhiteList>
        -->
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
            <discoveryProtocol>SIMPLE</discoveryProtocol>
            <leaseDuration>
              <sec>2</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
          <!-- Without multicast: the cell PCs as unicast initial peers (every PC lists all).
          <initialPeersList>
            <locator><udpv4><address>192.168.10.11</address></udpv4></locator>
            <locator><udpv4><address>192.168.10.12</address></udpv4></locator>
          </initialPeersList>
          -->
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
