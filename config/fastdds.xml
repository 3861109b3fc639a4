<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS defaults for the stack (exported by ./qt as FASTRTPS_DEFAULT_PROFILES_FILE unless
     already set). A reliable writer learns that its readers have a message when they answer
     its heartbeat; Fast DDS's default heartbeat period is 3 s, so a stopping node, which waits
     until its messages are acknowledged (qt_common/node_main.py), waited 2.5 s on average.
     At 100 ms it waits about 50 ms. 20 ms cost a publisher about 20 µs more per message (its
     event thread woken to re-arm the heartbeat; measured with one publisher and one reader
     process, 86 against 68 µs of CPU per message). ROS QoS (reliability, history, durability)
     is unchanged. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="qt_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
