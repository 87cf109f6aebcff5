<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS participant defaults for the pointing_teach executables (pointing_teach.nodes.runtime
  points FASTRTPS_DEFAULT_PROFILES_FILE here unless the user set a profile of their own).

  The one change from Fast DDS's built-in transports: a 16 MiB shared-memory segment instead of
  512 KiB. A writer keeps each sample it sends in its segment until every reader has taken it;
  a 640x480 rgb8 frame (900 KiB) does not even fit the default one, so a best-effort camera
  lost most of its frames on one machine (benchmark transport: 2 to 37 % delivered, 100 % with
  this segment). UDPv4 stays for discovery and for other machines.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>pointing_teach_shm</transport_id>
      <type>SHM</type>
      <segment_size>16777216</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>pointing_teach_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="pointing_teach_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>pointing_teach_shm</transport_id>
        <transport_id>pointing_teach_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
