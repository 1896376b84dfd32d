<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS (2.14) profile of the identifier node when no other profile is in effect (no
  FASTRTPS_DEFAULT_PROFILES_FILE, e.g. subnet discovery): the bounded sample reader of
  localhost_only.xml without its transport restriction. The identifier sets
  FASTRTPS_DEFAULT_PROFILES_FILE to this file and RMW_FASTRTPS_USE_QOS_FROM_XML=1 for itself
  (ebf_identifier/nodes/sample_memory.py); a profile of the user's own is left alone.
  Schema: share/fastRTPS_profiles.xsd of the fastrtps wheel.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <participant profile_name="ebf_identifier_bounded_samples" is_default_profile="true">
        <rtps>
            <builtin>
                <!-- as rmw_fastrtps (discovery messages bigger than 5000 bytes) -->
                <readerHistoryMemoryPolicy>PREALLOCATED_WITH_REALLOC</readerHistoryMemoryPolicy>
                <writerHistoryMemoryPolicy>PREALLOCATED_WITH_REALLOC</writerHistoryMemoryPolicy>
            </builtin>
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
