<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS 2.9 profile for a third-party client of an attractor run
  (DESIGN.md "Talking to a run from your own program").

  Loopback only, like the project's own participants (common/dds/participant.cc):
  builtin transports off; one UDPv4 transport whitelisted to 127.0.0.1 (no
  shared memory: Fast DDS 2.9 does not always recover a shared-memory port
  whose process was killed); metatraffic unicast, user data and initial peers
  at 127.0.0.1 (participant ids 0..31); no multicast locator at all. Nothing
  leaves the host.

  The partition is the run id. Fast DDS 2.9 does not expand environment
  variables in XML: replace every ATTRACTOR_RUN_ID below by the run id
  (e.g. sed "s/ATTRACTOR_RUN_ID/$RUN_ID/g"), or set the partition in code
  on the PublisherQos / SubscriberQos after loading the profile.

  Load it explicitly (DomainParticipantFactory::load_XML_profiles_file) or
  through FASTRTPS_DEFAULT_PROFILES_FILE=this-file, then create entities with
  the profile names:
    participant                      attractor_client
    Policy / EpisodePolicy reader    attractor_policy_reader
    EvalReport reader                attractor_eval_report_reader
    Trajectory reader                attractor_trajectory_reader
    Trajectory writer                attractor_trajectory_writer
  (create_participant_with_profile, create_subscriber_with_profile +
  create_datareader_with_profile, create_publisher_with_profile +
  create_datawriter_with_profile; each reader/writer profile also holds the
  partition of its subscriber/publisher). The domain id is the run's
  DDS domain (the number the learner, actors and evaluator were given), passed to
  create_participant_with_profile.
  This profile is for open runs. For a run started with dds-security, print
  its secured counterpart (the run id set, the builtin security plugins'
  properties for the run's "client" identity added to the participant):
    deploy/security client-profile CREDENTIALS_DIR RUN_ID > client.xml
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>attractor_client_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="attractor_client">
      <rtps>
        <name>third-party-client</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
        <userTransports>
          <transport_id>attractor_client_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SIMPLE</discoveryProtocol>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
          <avoid_builtin_multicast>true</avoid_builtin_multicast>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- attractor/Policy and attractor/EpisodePolicy: the learner's writers are
         reliable and transient-local, so a late reader gets the newest policy. -->
    <data_reader profile_name="attractor_policy_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <partition><names><name>ATTRACTOR_RUN_ID</name></names></partition>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- attractor/EvalReport: reliable, transient-local (the evaluator keeps 1024). -->
    <data_reader profile_name="attractor_eval_report_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1024</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <partition><names><name>ATTRACTOR_RUN_ID</name></names></partition>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- attractor/Trajectory reader: the actors' writers are reliable, volatile,
         keep-all and block up to 10 s when a reliable reader does not
         acknowledge: a reader must keep up (take promptly). -->
    <data_reader profile_name="attractor_trajectory_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <partition><names><name>ATTRACTOR_RUN_ID</name></names></partition>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- attractor/Trajectory writer: the learner's reader is reliable and volatile. -->
    <data_writer profile_name="attractor_trajectory_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <partition><names><name>ATTRACTOR_RUN_ID</name></names></partition>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
  </profiles>
</dds>
