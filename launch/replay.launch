<!-- Replay a recorded bag with its simulated clock into the analyzer.
     roslaunch granular_langevin replay.launch bag:=RUN.bag [rate:=1000] [analysis_file:=OUT.json] [max_samples:=N] -->
<launch>
  <arg name="bag"/>
  <arg name="rate" default="1000"/>  <!-- simulated time units per wall second / bag rate -->
  <arg name="analysis_file" default=""/>
  <arg name="exit_when_done" default="true"/>
  <arg name="max_samples" default="0"/>  <!-- analyzer's record cap [samples]; 0 = a quarter of the memory -->
  <param name="/use_sim_time" value="true"/>
  <node pkg="rosbag" type="play" name="play" output="screen" required="$(arg exit_when_done)"
        args="--clock --delay 2 --rate $(arg rate) $(arg bag)"/>  <!-- delay: subscribers first -->
  <!-- The analyzer's parameters (analyzer.launch says what each is; "" = its default). -->
  <arg name="bands" default=""/>
  <arg name="update_every" default=""/>
  <arg name="update_seconds" default=""/>
  <arg name="window" default=""/>
  <arg name="idle_seconds" default=""/>
  <arg name="max_duty" default=""/>
  <arg name="max_ordinates" default=""/>
  <arg name="hann" default=""/>
  <arg name="segments" default=""/>
  <arg name="before_collapse" default=""/>
  <include file="$(find granular_langevin)/launch/analyzer.launch">
    <arg name="analysis_file" value="$(arg analysis_file)"/>
    <arg name="max_samples" value="$(arg max_samples)"/>
    <arg name="bands" value="$(arg bands)"/>
    <arg name="update_every" value="$(arg update_every)"/>
    <arg name="update_seconds" value="$(arg update_seconds)"/>
    <arg name="window" value="$(arg window)"/>
    <arg name="idle_seconds" value="$(arg idle_seconds)"/>
    <arg name="max_duty" value="$(arg max_duty)"/>
    <arg name="max_ordinates" value="$(arg max_ordinates)"/>
    <arg name="hann" value="$(arg hann)"/>
    <arg name="segments" value="$(arg segments)"/>
    <arg name="before_collapse" value="$(arg before_collapse)"/>
  </include>
</launch>
