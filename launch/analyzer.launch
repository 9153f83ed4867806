<!-- The analyzer node with its launch arguments (every parameter of the node, with its
     default); included by simulation.launch and replay.launch. -->
<launch>
  <arg name="analysis_file" default="none" doc="the analyzer's latest result as JSON; none = no file"/>
  <arg name="replicas" default="1" doc="the simulator's replicas [1, 256], merged (replica k under replica&lt;k&gt;/)"/>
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
  <!-- clear_params: parameters an earlier launch left on the master go. -->
  <node pkg="granular_langevin" type="analyzer" name="analyzer" output="screen" clear_params="true">
    <param name="summary_file" value="$(arg analysis_file)" unless="$(eval arg('analysis_file') == 'none')"/>
    <param name="replicas" value="$(arg replicas)" type="int"/>
    <param name="bands" value="$(arg bands)" type="str"/>
    <param name="update_every" value="$(arg update_every)" type="int"/>
    <param name="update_seconds" value="$(arg update_seconds)" type="double"/>
    <param name="window" value="$(arg window)" type="int"/>
    <param name="idle_seconds" value="$(arg idle_seconds)" type="double"/>
    <param name="max_duty" value="$(arg max_duty)" type="double"/>
    <param name="max_ordinates" value="$(arg max_ordinates)" type="int"/>
    <param name="hann" value="$(arg hann)" type="bool"/>
    <param name="partial" value="$(arg partial)" type="bool"/>
    <param name="segment_length" value="$(arg segment_length)" type="int"/>
    <param name="before_collapse" value="$(arg before_collapse)" type="bool"/>
  </node>
</launch>
