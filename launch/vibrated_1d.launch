<!-- 1D rods on a vibrating plate (default: the paper's Fig. 3 scene), paced so that its COM oscillation lasts about a wall second.
     roslaunch granular_langevin vibrated_1d.launch [scene:=...] [real_time_factor:=0] [replicas:=K] [record:=true bag:=OUT.bag] [rviz:=true] [plot:=true]
     Every arg: roslaunch's ros-args option lists them (simulation.launch says what each is). -->
<launch>
  <arg name="scene" default="$(find granular_langevin)/config/scenes/vibrated_1d_fig3.yaml" doc="scene YAML (config/scenes/*.yaml)"/>
  <arg name="duration" default="scene" doc="averaged simulated time [time]; scene = the scene's"/>
  <arg name="seed" default="scene" doc="random seed; scene = the scene's"/>
  <arg name="replicas" default="1" doc="independent replicas [1, 256], each on its own thread, merged by the analyzer"/>
  <arg name="seconds_per_c_over_g" default="0.25" doc="the physics pace: wall s per c/g of the gas [0, 3600] (the COM oscillates in a few c/g); used when real_time_factor is physics"/>
  <arg name="real_time_factor" default="physics" doc="simulated time per wall second [0, 1e12]; 0 = as fast as possible; physics = the physics pace"/>
  <arg name="samples_per_message" default="65536" doc="samples per telemetry batch [1, 1e6]"/>
  <arg name="status_rate" default="20" doc="/status and /diagnostics rate [10, 100] wall Hz"/>
  <arg name="states_rate" default="10" doc="/particles and /markers rate [0.01, 1000] wall Hz (only while subscribed)"/>
  <arg name="wait_timeout" default="30" doc="wall s to wait for the analyzer before streaming [0, 3600]"/>
  <arg name="record" default="false" doc="the simulator writes every sample to a bag"/>
  <arg name="bag" default="auto" doc="the bag's path; auto = granular_langevin_DATE_TIME.bag in $ROS_HOME"/>
  <arg name="overwrite" default="false" doc="let the bag and summary files replace existing files"/>
  <arg name="rviz" default="false" doc="open RViz with config/rviz/granular.rviz"/>
  <arg name="plot" default="false" doc="open rqt_plot on the fits, a wall minute of the stream in view (rosrun granular_langevin live_plot)"/>
  <arg name="summary_file" default="none" doc="the simulator's final JSON summary; none = no file"/>
  <arg name="analyzer" default="true" doc="run the analyzer beside the simulator"/>
  <arg name="analysis_file" default="none" doc="the analyzer's latest result as JSON; none = no file"/>
  <arg name="linger" default="2.0" doc="wall s the simulator stays after its last sample [0, 3600]"/>
  <arg name="end_launch" default="true" doc="the stream's end ends the launch (no REQUIRED-process banner)"/>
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
  <arg name="ns" default="/" doc="every node, topic and service under this namespace (its own clock there); / = the root"/>
  <include file="$(find granular_langevin)/launch/simulation.launch" pass_all_args="true"/>
</launch>
