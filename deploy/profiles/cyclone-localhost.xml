<?xml version="1.0" encoding="UTF-8"?>
<!--
  sprayplan-cyclone-client's localhost-only Eclipse Cyclone DDS 0.10 configuration, the
  counterpart of localhost.xml for Fast DDS. Compiled into the client at build time; setting
  CYCLONEDDS_URI replaces it (a plant's own configuration).

  - Only the loopback interface, no multicast: nothing leaves the host.
  - Discovery is unicast to the peer 127.0.0.1. Cyclone then sends its participant announcements
    to the well-known RTPS unicast discovery ports of participant indices 0 .. 31 of the domain
    (7400 + 250·domain + 10 + 2·index), the ports Fast DDS's participants of localhost.xml listen
    on, and Fast DDS (maxInitialPeersRange 32) reaches the index this participant takes.
  - Cyclone speaks UDP only: the Fast DDS side offers UDPv4 on 127.0.0.1 next to its shared
    memory, and picks UDP for this peer.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
