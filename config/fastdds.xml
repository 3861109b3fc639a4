<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS defaults for the stack (exported by ./qt as FASTRTPS_DEFAULT_PROFILES_FILE unless
     already set). A reliable writer learns that its readers have a message when they answer
     its heartbeat; Fast DDS's default heartbeat period is 3 s, so a stopping node, which waits
     until its messages are acknowledged (qt_common/node_main.py), waited 2.5 s on average.
     At 100 ms it waits about 50 ms. 20 ms cost a publisher about 20 µs more per message (its
     event thread woken to re-arm the heartbeat; measured with one publisher and one reader
     process, 86 against 68 µs of CPU per message). ROS QoS (reliability, history, durability)
     is unchanged.
     A participant also announces itself every 250 ms instead of Fast DDS's 3 s: with
     localhost-only discovery two of a run's seven participants were seen by the bring-up
     only at that periodic announcement, 2.6 s after they started, so every run waited 3.6 s
     for its graph; now 1.3-1.7 s (hover, 0.2 s flight: 5.5 -> 3.3 s per run). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="qt_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <participant profile_name="qt_default_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
