<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Opt-in Fast DDS profile for hdc_node: the node's DDS reception threads (dds.shm.<port>,
  dds.udp.<port>) at SCHED_FIFO 45 and its timed-events thread (dds.ev.<n>) at 44, below
  the tick thread's default thread_priority of 50. A command then reaches the node without
  waiting for a CPU behind normal threads (docs/NODE.md, Flood, has what it gains and costs).

    FASTRTPS_DEFAULT_PROFILES_FILE=config/fastdds/realtime_reception.xml hdc_node

  (installed as share/fuzzy_hdc_ros/config/fastdds/realtime_reception.xml). Set it for the
  node's process only: every process that reads it gets these threads. It
  needs the same permission as thread_priority (CAP_SYS_NICE or an rtprio limit); where the
  OS refuses, Fast DDS logs an error and the threads keep normal scheduling.
  Fast DDS (2.14, ROS 2 Jazzy) applies the reception thread settings only to builtin
  transports declared after them, hence <builtinTransports>DEFAULT (shared memory and UDPv4,
  Fast DDS's own default).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="hdc_realtime_reception" is_default_profile="true">
      <rtps>
        <builtin_transports_reception_threads>
          <scheduling_policy>1</scheduling_policy>
          <priority>45</priority>
        </builtin_transports_reception_threads>
        <builtinTransports>DEFAULT</builtinTransports>
        <timed_events_thread>
          <scheduling_policy>1</scheduling_policy>
          <priority>44</priority>
        </timed_events_thread>
      </rtps>
    </participant>
  </profiles>
</dds>
