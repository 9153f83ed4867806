<!-- Replay a recorded bag with its simulated clock into the analyzer, as fast as the analyzer
     takes it (rate auto: from the bag, a pace that loses no sample), then end.
     roslaunch granular_langevin replay.launch bag:=RUN.bag [rate:=R] [analysis_file:=OUT.json] -->
<launch>
  <arg name="bag" doc="the bag to replay (simulate --bag, or record:=true)"/>
  <arg name="rate" default="auto" doc="rosbag play rate (simulated time per wall second); auto = from the bag: samples_per_second of its samples"/>
  <arg name="samples_per_second" default="2e6" doc="with rate auto: samples replayed per wall second"/>
  <arg name="exit_when_done" default="true" doc="the end of the bag ends the launch"/>
  <arg name="analysis_file" default="none" doc="the analyzer's latest result as JSON; none = no file"/>
  <arg name="bands" default="0.2:8,0.5:20" doc="analyzer fit bands in omega-hat, LO:HI,LO:HI"/>
  <arg name="update_every" default="65536" doc="samples between analyses [64, 1e9]"/>
  <arg name="update_seconds" default="2" doc="wall s between analyses while samples come [0.1, 3600]"/>
  <arg name="window" default="262144" doc="the rolling window fit's length [64, 1e9] samples"/>
  <arg name="idle_seconds" default="1" doc="analyse what is there after this long without data [0.01, 3600] wall s"/>
  <arg name="max_duty" default="0.25" doc="largest share of wall time in rolling analyses [0.01, 1]"/>
  <arg name="max_ordinates" default="65536" doc="raw spectrum arrays are block-averaged beyond this [16, 1e8]"/>
  <arg name="hann" default="false" doc="Hann taper before the periodogram (true/false)"/>
  <arg name="partial" default="false" doc="also the Langevin fit of the part of Z that E_K does not explain, on ~partial_fit (true/false)"/>
  <arg name="segment_length" default="0" doc="samples per periodogram segment; 0 = from the lowest band edge (0 or [64, 16777216])"/>
  <arg name="before_collapse" default="false" doc="analyse a collapsed stream's samples (true/false)"/>
  <param name="/use_sim_time" value="true"/>
  <!-- replay_bag runs rosbag play with the rate; delay: the analyzer subscribes first. -->
  <node pkg="granular_langevin" type="replay_bag" name="play" output="screen" required="$(arg exit_when_done)"
        args="$(arg bag) --rate $(arg rate) --samples-per-second $(arg samples_per_second) --delay 2"/>
  <include file="$(find granular_langevin)/launch/analyzer.launch">
    <arg name="analysis_file" value="$(arg analysis_file)"/>
    <arg name="bands" value="$(arg bands)"/>
    <arg name="update_every" value="$(arg update_every)"/>
    <arg name="update_seconds" value="$(arg update_seconds)"/>
    <arg name="window" value="$(arg window)"/>
    <arg name="idle_seconds" value="$(arg idle_seconds)"/>
    <arg name="max_duty" value="$(arg max_duty)"/>
    <arg name="max_ordinates" value="$(arg max_ordinates)"/>
    <arg name="hann" value="$(arg hann)"/>
    <arg name="partial" value="$(arg partial)"/>
    <arg name="segment_length" value="$(arg segment_length)"/>
    <arg name="before_collapse" value="$(arg before_collapse)"/>
  </include>
</launch>
