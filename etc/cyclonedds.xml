<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS for handeyed and its clients: loopback only. Peers find each
     other by unicast on 127.0.0.1 (lo has no multicast here); up to 20
     participants per domain on the host. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces><NetworkInterface name="lo"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <Peers><Peer address="127.0.0.1"/></Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
