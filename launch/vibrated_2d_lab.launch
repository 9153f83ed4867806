<!-- A lab-sized bed in SI units (config/scenes/vibrated_2d_lab.yaml) at real time: its COM oscillates about once a second.
     roslaunch granular_langevin vibrated_2d_lab.launch [scene:=...] [real_time_factor:=0] [replicas:=K] [record:=true bag:=OUT.bag] [rviz:=true]
     Every arg: roslaunch's ros-args option lists them (simulation.launch says what each is). -->
<launch>
  <arg name="scene" default="$(find granular_langevin)/config/scenes/vibrated_2d_lab.yaml" doc="scene YAML (config/scenes/*.yaml)"/>
  <arg name="duration" default="" doc="averaged simulated time [time]; empty = the scene's"/>
  <arg name="seed" default="" doc="random seed; empty = the scene's"/>
  <arg name="replicas" default="1" doc="independent replicas [1, 256], each on its own thread, merged by the analyzer"/>
  <arg name="seconds_per_c_over_g" default="0.25" doc="the physics pace: wall s per c/g of the gas [0, 3600] (the COM oscillates in a few c/g); used when real_time_factor is empty"/>
  <arg name="real_time_factor" default="1" doc="simulated time per wall second [0, 1e12]; 0 = as fast as possible; empty = the physics pace"/>
  <arg name="samples_per_message" default="" doc="samples per telemetry batch [1, 1e6]; empty = 65536"/>
  <arg name="status_rate" default="20" doc="/status and /diagnostics rate [10, 100] wall Hz"/>
  <arg name="states_rate" default="10" doc="/particles and /markers rate [0.01, 1000] wall Hz (only while subscribed)"/>
  <arg name="wait_timeout" default="30" doc="wall s to wait for the analyzer before streaming [0, 3600]"/>
  <arg name="record" default="false" doc="the simulator writes every sample to a bag"/>
  <arg name="bag" default="" doc="the bag's path; empty = granular_langevin_DATE_TIME.bag in $ROS_HOME"/>
  <arg name="overwrite" default="false" doc="let the bag and summary files replace existing files"/>
  <arg name="rviz" default="false" doc="open RViz with config/rviz/granular.rviz"/>
  <arg name="summary_file" default="" doc="the simulator's final JSON summary; empty = none"/>
  <arg name="analyzer" default="true" doc="run the analyzer beside the simulator"/>
  <arg name="analysis_file" default="" doc="the analyzer's latest result as JSON; empty = none"/>
  <arg name="linger" default="2.0" doc="wall s the simulator stays after its last sample [0, 3600]"/>
  <arg name="end_launch" default="true" doc="the stream's end ends the launch (no REQUIRED-process banner)"/>
  <arg name="max_samples" default="0" doc="the analyzer's record cap [samples]; 0 = a quarter of the memory"/>
  <arg name="bands" default="" doc="analyzer fit bands in omega-hat, LO:HI,LO:HI; empty = 0.2:8,0.5:20"/>
  <arg name="update_every" default="" doc="samples between analyses [64, 1e9]; empty = 65536"/>
  <arg name="update_seconds" default="" doc="wall s between analyses while samples come [0.1, 3600]; empty = 2"/>
  <arg name="window" default="" doc="the rolling window fit's length [64, 1e9] samples; empty = 262144"/>
  <arg name="idle_seconds" default="" doc="analyse what is there after this long without data [0.01, 3600] wall s; empty = 1"/>
  <arg name="max_duty" default="" doc="largest share of wall time in rolling analyses [0.01, 1]; empty = 0.25"/>
  <arg name="max_ordinates" default="" doc="raw spectrum arrays are block-averaged beyond this [16, 1e8]; empty = 65536"/>
  <arg name="hann" default="" doc="Hann taper before the periodogram (true/false); empty = false"/>
  <arg name="segments" default="" doc="Bartlett segments [1, 1e5]; empty = 1"/>
  <arg name="before_collapse" default="" doc="analyse a collapsed stream's samples (true/false); empty = false"/>
  <arg name="ns" default="/" doc="every node, topic and service under this namespace (its own clock there); / = the root"/>
  <include file="$(find granular_langevin)/launch/simulation.launch" pass_all_args="true"/>
</launch>
