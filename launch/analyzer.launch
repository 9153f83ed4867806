<!-- The analyzer node with its launch arguments (every parameter of the node; empty = its
     default); included by simulation.launch and replay.launch. -->
<launch>
  <arg name="analysis_file" default="" doc="the analyzer's latest result as JSON; empty = none"/>
  <arg name="replicas" default="1" doc="the simulator's replicas [1, 256], merged (replica k under replica&lt;k&gt;/)"/>
  <arg name="max_samples" default="0" doc="record cap [samples]; 0 = a quarter of the memory"/>
  <arg name="bands" default="" doc="fit bands in omega-hat, LO:HI,LO:HI; empty = 0.2:8,0.5:20"/>
  <arg name="update_every" default="" doc="samples between analyses [64, 1e9]; empty = 65536"/>
  <arg name="update_seconds" default="" doc="wall s between analyses while samples come [0.1, 3600]; empty = 2"/>
  <arg name="window" default="" doc="the rolling window fit's length [64, 1e9] samples; empty = 262144"/>
  <arg name="idle_seconds" default="" doc="analyse what is there after this long without data [0.01, 3600] wall s; empty = 1"/>
  <arg name="max_duty" default="" doc="largest share of wall time in rolling analyses [0.01, 1]; empty = 0.25"/>
  <arg name="max_ordinates" default="" doc="raw spectrum arrays are block-averaged beyond this [16, 1e8]; empty = 65536"/>
  <arg name="hann" default="" doc="Hann taper before the periodogram (true/false); empty = false"/>
  <arg name="segments" default="" doc="Bartlett segments [1, 1e5]; empty = 1"/>
  <arg name="before_collapse" default="" doc="analyse a collapsed stream's samples (true/false); empty = false"/>
  <!-- clear_params: parameters an earlier launch left on the master (a max_samples cap) go. -->
  <node pkg="granular_langevin" type="analyzer" name="analyzer" output="screen" clear_params="true">
    <param name="summary_file" value="$(arg analysis_file)"/>
    <param name="replicas" value="$(arg replicas)" type="int"/>
    <param name="max_samples" value="$(arg max_samples)" type="double"/>
    <param name="bands" value="$(arg bands)" type="str" unless="$(eval arg('bands') == '')"/>
    <param name="update_every" value="$(arg update_every)" type="int" unless="$(eval arg('update_every') == '')"/>
    <param name="update_seconds" value="$(arg update_seconds)" type="double" unless="$(eval arg('update_seconds') == '')"/>
    <param name="window" value="$(arg window)" type="int" unless="$(eval arg('window') == '')"/>
    <param name="idle_seconds" value="$(arg idle_seconds)" type="double" unless="$(eval arg('idle_seconds') == '')"/>
    <param name="max_duty" value="$(arg max_duty)" type="double" unless="$(eval arg('max_duty') == '')"/>
    <param name="max_ordinates" value="$(arg max_ordinates)" type="int" unless="$(eval arg('max_ordinates') == '')"/>
    <param name="hann" value="$(arg hann)" type="bool" unless="$(eval arg('hann') == '')"/>
    <param name="segments" value="$(arg segments)" type="int" unless="$(eval arg('segments') == '')"/>
    <param name="before_collapse" value="$(arg before_collapse)" type="bool" unless="$(eval arg('before_collapse') == '')"/>
  </node>
</launch>
