<?xml version="1.0" encoding="UTF-8"?>
<!--
  eCompass-DDS QoS profiles (Fast DDS 2.9 XML). Components look profiles up by these names; edit
  them here (or point ECOMPASS_PROFILES / -\-profiles at your own copy) without rebuilding.
  Intent per topic: DESIGN.md, "Topics".
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <!-- Every participant. The lease decides how long a dead participant (killed, crashed,
         unplugged) is still believed alive. Fast DDS 2.9 did not flag the liveliness of a killed
         writer while the topic had other live writers, so a killed fusion keeps the ownership of
         ecompass/heading, and its restarted copy or standby is not heard, until this lease runs
         out: tests/integration/fault_test measured gaps of 8-21 s with 20 s and 0.5-2 s with 3 s.
         20 s stays the default: with 3 s, on a 2-core machine stalled for seconds by load, live
         participants were dropped and a subscriber (the demo) stopped receiving for good. Lower
         it (e.g. 5 s, announcements 1 s) where hosts are never starved and failover must be fast. -->
    <participant profile_name="ecompass.participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>20</sec></leaseDuration>
            <leaseAnnouncement><sec>3</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <!-- The same participant as a client of a Discovery Server, for networks that drop
         multicast (deploy/README.md, "Running on separate machines"). Chosen with
         `-\-participant-profile ecompass.participant.discovery_client` (config key
         participant-profile, env ECOMPASS_PARTICIPANT_PROFILE). Set the address to the host
         that runs `fastdds discovery -i 0 -l ADDRESS -p 11811`; the prefix is the one that
         server id 0 takes (44.53.<id in hex>.5f.45.50.52.4f.53.49.4d.41). Instead of this
         profile, env ROS_DISCOVERY_SERVER=ADDRESS:11811 makes the default profile a client of
         the same server (Fast DDS reads it). Data still goes directly between the components;
         only discovery goes through the server, so running components keep talking while it
         is down (tests/integration/discovery_server_test). -->
    <participant profile_name="ecompass.participant.discovery_client">
      <rtps>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>192.168.1.10</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
            <leaseDuration><sec>20</sec></leaseDuration>
            <leaseAnnouncement><sec>3</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <!-- Raw and calibrated samples: no loss at full CAN bus load. KEEP_ALL: PLATFORM.md saw
         KEEP_LAST 100 lose 11 of 10,000 samples under shared memory.
         Instances: every sensor module is an instance (sensor_id is the key). Fast DDS never
         frees a writer's or reader's instance slot, and a write or sample beyond max_instances is
         refused for good (Fast DDS's default is 10; this profile had 4): 4096 matches the
         components' largest -\-max-sensors. max_samples 0 = no total bound, so that
         max_samples >= max_instances x max_samples_per_instance holds; the bound is per module
         (25,000 unacknowledged samples: 25 s at 1 kHz).
         Heartbeat every 100 ms (Fast DDS's default is 3 s), because of how a restarted
         subscriber catches up: a killed subscriber's reader stays matched until its participant
         lease runs out (20 s), and its unacknowledged samples stay in this KEEP_ALL history. A
         new reader (a restarted fusion or calibrator, a standby) is told by each heartbeat that
         the history starts there, asks for that range, and Fast DDS 2.9 answers 256 sequence
         numbers per request (a GAP: nothing of it is for a VOLATILE reader), one request per
         heartbeat. Samples are delivered in order, so the new reader delivered nothing until it
         had walked the dead reader's backlog: at 100-200 Hz that took 8-60 s with 3 s heartbeats
         (packet captures; fault_test's restarted fusion and pipeline_test's standby gave no
         heading for over 60 s), and 0.4-4 s in 60 restarts with 100 ms. A dropped datagram is
         also repaired within 100 ms. 20 ms made the reader of tests/integration/many_modules_test
         never finish its exit (3 of 3 runs).
         No DDS deadline or liveliness here, on purpose: in Fast DDS 2.9 every sample written or
         received restarts those timers, which wakes the middleware's event thread, and on these
         machines that made each component cost about a third more CPU (tests/bench/
         bench_pipeline, README). The fusion enforces the same deadline on arrival times
         (`ecompass fusion -\-stale-after`, 0.5 s) and the heading topic keeps both policies. To
         have DDS watch the sample topics as well, add to BOTH profiles below:
           <deadline><period><sec>0</sec><nanosec>500000000</nanosec></period></deadline>
           <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>2</sec></lease_duration></liveliness>
         (the fusion counts deadline_missed / liveliness_lost and flags stale input from them). -->
    <data_writer profile_name="ecompass.sample.writer">
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>0</max_samples><max_instances>4096</max_instances>
          <max_samples_per_instance>25000</max_samples_per_instance><allocated_samples>1000</allocated_samples></resourceLimitsQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <times><heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times>
    </data_writer>
    <data_reader profile_name="ecompass.sample.reader">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>0</max_samples><max_instances>4096</max_instances>
          <max_samples_per_instance>25000</max_samples_per_instance><allocated_samples>1000</allocated_samples></resourceLimitsQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- Every keyed topic below holds up to 4096 instances (sensor modules, or components for
         the status): Fast DDS's default of 10 refused the 11th module's calibration and heading. -->
    <!-- Calibration: a late or restarted subscriber gets the current calibration at once. -->
    <data_writer profile_name="ecompass.calibration.writer">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance></resourceLimitsQos></topic>
    </data_writer>
    <data_reader profile_name="ecompass.calibration.reader">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance></resourceLimitsQos></topic>
    </data_reader>

    <!-- Heading: durable depth 1 for late joiners, deadline and liveliness so subscribers see a
         dead producer, EXCLUSIVE ownership so a standby fusion takes over (its strength is set
         per instance on the command line). -->
    <data_writer profile_name="ecompass.heading.writer">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>500000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind>
          <lease_duration><sec>2</sec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>500000000</nanosec></announcement_period></liveliness>
        <ownership><kind>EXCLUSIVE</kind></ownership>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance></resourceLimitsQos></topic>
    </data_writer>
    <data_reader profile_name="ecompass.heading.reader">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>500000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind>
          <lease_duration><sec>2</sec></lease_duration></liveliness>
        <ownership><kind>EXCLUSIVE</kind></ownership>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>100</depth></historyQos>
        <resourceLimitsQos><max_samples>409600</max_samples><max_instances>4096</max_instances><max_samples_per_instance>100</max_samples_per_instance></resourceLimitsQos></topic>
    </data_reader>

    <!-- Status: KEEP_LAST 1 per component, durable. Liveliness (a once-a-second topic, so the
         timers cost nothing) tells `ecompass status` and other watchers that a component died:
         its instance turns NOT_ALIVE_NO_WRITERS once the 2 s lease lapses. -->
    <data_writer profile_name="ecompass.status.writer">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind>
          <lease_duration><sec>2</sec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>500000000</nanosec></announcement_period></liveliness>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance></resourceLimitsQos></topic>
    </data_writer>
    <data_reader profile_name="ecompass.status.reader">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind>
          <lease_duration><sec>2</sec></lease_duration></liveliness>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance></resourceLimitsQos></topic>
    </data_reader>

    <!-- Commands: reliable, volatile (a command is not replayed to a restarted calibrator). -->
    <data_writer profile_name="ecompass.command.writer">
      <qos><reliability><kind>RELIABLE</kind></reliability></qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos>
        <resourceLimitsQos><max_samples>40960</max_samples><max_instances>4096</max_instances><max_samples_per_instance>10</max_samples_per_instance></resourceLimitsQos></topic>
    </data_writer>
    <data_reader profile_name="ecompass.command.reader">
      <qos><reliability><kind>RELIABLE</kind></reliability></qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos>
        <resourceLimitsQos><max_samples>40960</max_samples><max_instances>4096</max_instances><max_samples_per_instance>10</max_samples_per_instance></resourceLimitsQos></topic>
    </data_reader>

    <!-- ROS 2 topics (-\-ros2: rt/ecompass/imu, mag, heading; reader: imu_raw, mag_raw). RELIABLE
         VOLATILE KEEP_LAST 10, the QoS of an rclcpp publisher by default: it matches ROS 2's
         default subscriptions and the sensor-data ones (BEST_EFFORT readers take from a RELIABLE
         writer), and a slow subscriber never holds the fusion back. -->
    <data_writer profile_name="ecompass.ros2.writer">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos></topic>
    </data_writer>
    <data_reader profile_name="ecompass.ros2.reader">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>100</depth></historyQos></topic>
    </data_reader>
  </profiles>
</dds>
