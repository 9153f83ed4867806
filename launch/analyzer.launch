<!-- The analyzer node with its launch arguments; included by simulation.launch and replay.launch. -->
<launch>
  <arg name="analysis_file" default=""/>     <!-- the analyzer's latest result as JSON -->
  <arg name="max_duty" default=""/>           <!-- CPU share for rolling analyses; "" = the node's default -->
  <arg name="max_samples" default="0"/>       <!-- record cap [samples]; 0 = a quarter of the memory -->
  <!-- clear_params: parameters an earlier launch left on the master (a max_samples cap) go. -->
  <node pkg="granular_langevin" type="analyzer" name="analyzer" output="screen" clear_params="true">
    <param name="summary_file" value="$(arg analysis_file)"/>
    <param name="max_duty" value="$(arg max_duty)" type="double" unless="$(eval arg('max_duty') == '')"/>
    <param name="max_samples" value="$(arg max_samples)" type="double"/>
  </node>
</launch>
