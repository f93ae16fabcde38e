<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS pinned to this machine: the loopback interface only, no multicast, and
     127.0.0.1 as the only peer, so no packet leaves it. Every DDS test runs with
     CYCLONEDDS_URI=file://<this file> (tests/CMakeLists.txt); README "On a robot" gives the
     same configuration and how to open it to a robot network. -->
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
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
