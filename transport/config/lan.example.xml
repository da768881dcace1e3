<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS on a real LAN (an example to edit; nothing uses it unless you point CYCLONEDDS_URI
     or a tool's config option at it):  CYCLONEDDS_URI=file:///path/to/lan.xml tp_listen ...
     - NetworkInterface: the NIC that faces the other hosts (see `ip -br addr`), by name or address.
     - Discovery: either multicast (AllowMulticast true, SPDP multicast on the LAN: hosts find each
       other with no list) or unicast peers (AllowMulticast false and one Peer per host, as below,
       for networks that drop multicast, e.g. most Wi-Fi and cloud networks).
     - Large samples: 64 KB UDP datagrams, fragments of 62000 B, and a 4 MiB receive buffer; the
       buffer must not exceed the kernel's net.core.rmem_max (sysctl), or participant creation fails.
     - Every host must use the same domain id (tool options domain and partition). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface name="eth0"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
      <FragmentSize>62000B</FragmentSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="192.168.10.21"/>  <!-- acquisition host 1 -->
        <Peer address="192.168.10.22"/>  <!-- acquisition host 2 -->
        <Peer address="192.168.10.30"/>  <!-- local station -->
      </Peers>
    </Discovery>
    <Internal><SocketReceiveBufferSize min="4MiB"/></Internal>
  </Domain>
</CycloneDDS>
