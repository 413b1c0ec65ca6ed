<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS 2.9 profile that deploy/discovery-server passes to
  fast-discovery-server (-x): the server's kind and lease. Its id, address
  and port come from the command line, which wins over this file.

  The clients hold the server's lease: 5 s, renewed every second. A server
  that dies without saying goodbye (SIGKILL, power loss) is dropped by every
  client 5 s later, and a client that has dropped it asks the server that
  answers next for everything again. A client that has not yet dropped it
  takes a restarted server for the old one and ignores what it relays, since
  Fast DDS 2.9 numbers the new server's discovery samples from 1 again: new
  peers then meet only one way. So deploy/discovery-server starts a server
  only once the previous one at that address and port has been gone for 6 s
  (README "Running across machines").
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="attractor_discovery_server" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <discoveryProtocol>SERVER</discoveryProtocol>
          <leaseDuration><sec>5</sec><nanosec>0</nanosec></leaseDuration>
          <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
