<!-- 1D rods on a vibrating plate (default: the paper's Fig. 3 scene).
     roslaunch granular_langevin vibrated_1d.launch [scene:=...] [duration:=T] [replicas:=K] [record:=true bag:=OUT.bag] [rviz:=true] -->
<launch>
  <arg name="scene" default="$(find granular_langevin)/config/scenes/vibrated_1d_fig3.yaml"/>
  <arg name="duration" default=""/>
  <arg name="seed" default=""/>
  <arg name="replicas" default="1"/>         <!-- independent replicas, merged by the analyzer -->
  <arg name="real_time_factor" default="0"/>
  <arg name="record" default="false"/>
  <arg name="bag" default=""/>               <!-- "" = granular_langevin_DATE_TIME.bag in $ROS_HOME -->
  <arg name="overwrite" default="false"/>    <!-- let the bag replace an existing file -->
  <arg name="rviz" default="false"/>
  <arg name="summary_file" default=""/>
  <arg name="analyzer" default="true"/>
  <arg name="analysis_file" default=""/>
  <arg name="linger" default="2.0"/>          <!-- wall s the simulator stays after its last sample -->
  <arg name="samples_per_message" default=""/>
  <arg name="ns" default="/"/>               <!-- every topic, service and node under it -->
  <arg name="max_samples" default="0"/>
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
  <include file="$(find granular_langevin)/launch/simulation.launch" pass_all_args="true"/>
</launch>
