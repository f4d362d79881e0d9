<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS for handeyed and its clients on a robot's network, with
     multicast discovery: set HANDEYE_DDS_INTERFACE to the interface that
     joins the robot's network (its name, e.g. eth0, or its address); the
     participants find each other by multicast on it. Where the network
     does not carry multicast, use cyclonedds-lan-unicast.xml. DDS Security
     (dds.security in handeyed.yaml, --identity in the clients) is what
     makes this profile safe on a shared network. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="${HANDEYE_DDS_INTERFACE:?set HANDEYE_DDS_INTERFACE to the robot network's interface}"/>
      </Interfaces>
      <AllowMulticast>true</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
    </Discovery>
  </Domain>
</CycloneDDS>
