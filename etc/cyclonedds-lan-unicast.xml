<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS on a robot's network that carries no multicast: discovery
     by unicast to one peer. HANDEYE_DDS_INTERFACE names this host's
     interface on that network; HANDEYE_DDS_PEER is the other side's
     address (on the control computer, a client's; on a client, the
     control computer's). Up to 30 participants per host. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="${HANDEYE_DDS_INTERFACE:?set HANDEYE_DDS_INTERFACE to the robot network's interface}"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
      <Peers><Peer address="${HANDEYE_DDS_PEER:?set HANDEYE_DDS_PEER to the other host's address}"/></Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
