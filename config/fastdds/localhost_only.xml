<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS (2.14, the version of the ROS 2 Jazzy wheels) profile of ebf_identifier: every
  participant sends and receives on the loopback interface only, plus shared memory between
  processes of this machine. Without it Fast DDS binds its UDP sockets to 0.0.0.0 and
  announces every interface's address, so ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST keeps
  only *discovery* on this machine: a participant elsewhere that names this host as a static
  peer (ROS_STATIC_PEERS) still matches and can publish. See docs/failure.md, "The network".

  Used by default: tools/env.sh and `ebf_identifier run` set FASTRTPS_DEFAULT_PROFILES_FILE
  to this file when discovery is LOCALHOST and the variable is not set already. To turn it
  off, set FASTRTPS_DEFAULT_PROFILES_FILE to an empty value; to replace it, to your file.
  Schema: share/fastRTPS_profiles.xsd of the fastrtps wheel.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <transport_descriptors>
        <transport_descriptor>
            <transport_id>ebf_udp_loopback</transport_id>
            <type>UDPv4</type>
            <interfaceWhiteList>
                <address>127.0.0.1</address>
            </interfaceWhiteList>
        </transport_descriptor>
        <transport_descriptor>
            <transport_id>ebf_shm</transport_id>
            <type>SHM</type>
        </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="ebf_identifier_localhost_only" is_default_profile="true">
        <rtps>
            <builtin>
                <!-- as rmw_fastrtps (discovery messages bigger than 5000 bytes) -->
                <readerHistoryMemoryPolicy>PREALLOCATED_WITH_REALLOC</readerHistoryMemoryPolicy>
                <writerHistoryMemoryPolicy>PREALLOCATED_WITH_REALLOC</writerHistoryMemoryPolicy>
            </builtin>
            <userTransports>
                <transport_id>ebf_udp_loopback</transport_id>
                <transport_id>ebf_shm</transport_id>
            </userTransports>
            <useBuiltinTransports>false</useBuiltinTransports>
        </rtps>
    </participant>
    <!--
      The identifier's bounded sample reader (docs/failure.md, "Floods"). These profiles take
      effect only where RMW_FASTRTPS_USE_QOS_FROM_XML=1, which the identifier node sets for
      itself when its profile is localhost_only.xml or bounded_samples.xml; elsewhere rmw_fastrtps
      overrides the memory policy, data sharing and publication mode they set, so other
      processes are unchanged. With the variable set, rmw_fastrtps leaves those three to the
      XML, so the defaults below restate its own choices for every other endpoint, and
      PREALLOCATED for /ebf/plant/sample: buffers of PlantSample's maximum serialized size (it
      is a bounded type), and a sample larger than that refused when its first fragment
      arrives, before any memory is allocated for it.
    -->
    <data_writer profile_name="ebf_rmw_default_writer" is_default_profile="true">
        <qos>
            <publishMode><kind>SYNCHRONOUS</kind></publishMode>
            <data_sharing><kind>OFF</kind></data_sharing>
        </qos>
        <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="ebf_rmw_default_reader" is_default_profile="true">
        <qos>
            <data_sharing><kind>OFF</kind></data_sharing>
        </qos>
        <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <data_reader profile_name="/ebf/plant/sample">
        <qos>
            <data_sharing><kind>OFF</kind></data_sharing>
        </qos>
        <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
</profiles>
