<!-- The analyzer node with its launch arguments (every parameter of the node; "" = its default);
     included by simulation.launch and replay.launch. -->
<launch>
  <arg name="analysis_file" default=""/>     <!-- the analyzer's latest result as JSON -->
  <arg name="replicas" default="1"/>          <!-- the simulator's replicas, merged (replica k under replica<k>/) -->
  <arg name="max_samples" default="0"/>       <!-- record cap [samples]; 0 = a quarter of the memory -->
  <arg name="bands" default=""/>  <!-- first and second fit bands in omega-hat, "LO:HI,LO:HI"; "" = 0.2:8,0.5:20 -->
  <arg name="update_every" default=""/>  <!-- samples between analyses; "" = 65536 -->
  <arg name="update_seconds" default=""/>  <!-- wall s between analyses while samples come; "" = 2 -->
  <arg name="window" default=""/>  <!-- sliding-window length [samples]; "" = 262144 -->
  <arg name="idle_seconds" default=""/>  <!-- analyse what is there after this long without data [wall s]; "" = 1 -->
  <arg name="max_duty" default=""/>  <!-- CPU share for rolling analyses; "" = 0.25 -->
  <arg name="max_ordinates" default=""/>  <!-- raw spectrum arrays are block-averaged beyond this; "" = 65536 -->
  <arg name="hann" default=""/>  <!-- Hann taper before the periodogram (true/false); "" = false -->
  <arg name="segments" default=""/>  <!-- Bartlett segments; "" = 1 -->
  <arg name="before_collapse" default=""/>  <!-- analyse a collapsed stream's samples (true/false); "" = false -->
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
