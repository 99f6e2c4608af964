<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS on the loopback interface only, for tests and single-host use (plumbd, plumb play
     and a ROS 2 node on one machine). Nothing is sent beyond 127.0.0.1. Discovery is unicast to
     localhost, because lo carries no multicast by default (and none in a fresh network
     namespace): every process takes its own participant index and pings the ports of the
     others. Use it with dds.config_xml or CYCLONEDDS_URI=file:///path/to/this/file. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <!-- No multicast: lo does not advertise it, and unicast discovery needs no route. -->
      <AllowMulticast>false</AllowMulticast>
      <!-- Large clouds (a 64-beam sweep is ~3 MB) travel as DATA_FRAG fragments. Cyclone's
           default fragment is 1344 B (an Ethernet MTU), 2300 of them per sweep; loopback's MTU
           is 64 KiB, so one fragment per datagram of up to 64 KiB: 48 per sweep. Not for a
           real network, where such datagrams would be IP-fragmented. -->
      <MaxMessageSize>65500B</MaxMessageSize>
      <FragmentSize>63000B</FragmentSize>
      <!-- Retransmits too may fill a loopback datagram. -->
      <MaxRexmitMessageSize>65500B</MaxRexmitMessageSize>
    </General>
    <Discovery>
      <!-- Each process on the host gets its own port pair; peers are pinged on indices up to
           the maximum, so at most this many DDS processes per domain on the host. -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
    <Internal>
      <!-- A sweep arrives as a 3 MB burst. With the kernel's default 208 KiB socket buffer
           the receiving socket overflows whenever its thread is not scheduled at once, and
           the lost fragments wait for the writer's next heartbeat and a NACK: 100 ms or more
           of added latency. Ask for 4 MiB; the kernel caps it at net.core.rmem_max (raise that
           with sysctl where it is smaller), and Cyclone goes on with what it was given. -->
      <SocketReceiveBufferSize min="default" max="4MiB"/>
      <!-- Reliable writers block instead of dropping when readers fall this far behind; 8 MB
           holds a couple of dense clouds plus a second of 1 kHz IMU in flight. -->
      <Watermarks>
        <WhcHigh>8MB</WhcHigh>
      </Watermarks>
    </Internal>
    <Tracing>
      <Verbosity>warning</Verbosity>
      <OutputFile>stderr</OutputFile>
    </Tracing>
  </Domain>
</CycloneDDS>
