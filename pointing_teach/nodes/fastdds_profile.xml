<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS participant defaults for the pointing_teach executables (pointing_teach.nodes.runtime
  points FASTRTPS_DEFAULT_PROFILES_FILE here unless the user set a profile of their own).

  The one change from Fast DDS's built-in transports: a 16 MiB shared-memory segment instead of
  512 KiB. A writer keeps each sample it sends in its segment until every reader has taken it;
  a 640x480 rgb8 frame (900 KiB) does not even fit the default one, so a best-effort camera
  lost most of its frames on one machine (benchmark transport: 2 to 37 % delivered, 100 % with
  this segment). UDPv4 stays for discovery and for other machines.

  And services wait up to 5 s, not 100 ms, for a new client's reply reader to be discovered
  before they send it the answer (rmw_fastrtps reads this from the "service" publisher profile's
  max_blocking_time). A client made just before its call, as `ros2 service call` and the
  console make them, can reach a server that has not yet discovered its reply reader; under
  load that took more than 100 ms, the server logged "failed to send response (timeout)" and
  the caller waited for an answer that never came (1 of 3 full test runs).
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
  <publisher profile_name="service">
    <qos>
      <reliability>
        <max_blocking_time>
          <sec>5</sec>
        </max_blocking_time>
      </reliability>
    </qos>
  </publisher>
</profiles>
