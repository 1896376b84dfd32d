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
            <userTransports>
                <transport_id>ebf_udp_loopback</transport_id>
                <transport_id>ebf_shm</transport_id>
            </userTransports>
            <useBuiltinTransports>false</useBuiltinTransports>
        </rtps>
    </participant>
</profiles>
