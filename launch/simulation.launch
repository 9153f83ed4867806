<!-- Simulator (+ its bag) + analyzer (+ RViz) for one scene; included by vibrated_1d.launch and
     thermal_2d.launch, which only choose the default scene. -->
<launch>
  <arg name="scene"/>
  <arg name="duration" default=""/>          <!-- averaged simulated time; "" = the scene's -->
  <arg name="seed" default=""/>              <!-- "" = the scene's -->
  <arg name="replicas" default="1"/>         <!-- independent replicas, each on its own thread, merged by the analyzer -->
  <arg name="real_time_factor" default="0"/> <!-- 0 = as fast as possible, 1 = real time -->
  <arg name="samples_per_message" default=""/> <!-- "" = the node's default -->
  <arg name="record" default="false"/>
  <arg name="bag" default=""/>               <!-- "" = granular_langevin_DATE_TIME.bag in $ROS_HOME -->
  <arg name="overwrite" default="false"/>    <!-- let the bag replace an existing file -->
  <arg name="rviz" default="false"/>
  <arg name="summary_file" default=""/>
  <arg name="analyzer" default="true"/>
  <arg name="analysis_file" default=""/>     <!-- the analyzer's latest result as JSON -->
  <arg name="linger" default="2.0"/>          <!-- wall s the simulator stays after its last sample -->
  <arg name="max_samples" default="0"/>       <!-- analyzer's record cap [samples]; 0 = a quarter of the memory -->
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

  <arg name="ns" default="/"/>               <!-- every topic, service and node under it; / = the root -->

  <!-- Simulated time everywhere, set before any node starts; the simulator publishes /clock. -->
  <param name="/use_sim_time" value="true"/>

  <!-- A suite in a namespace has its own clock there (/NS/clock), so that two suites on one
       master do not drive each other's time. -->
  <group ns="$(arg ns)">
  <remap from="/clock" to="$(eval '/' + arg('ns').strip('/') + '/clock')" unless="$(eval arg('ns').strip('/') == '')"/>

  <!-- clear_params: an earlier launch on the same master leaves its parameters there (a
       duration:=5 would otherwise still hold for the next launch that does not set it). -->
  <node pkg="granular_langevin" type="simulator" name="simulator" output="screen" required="true"
        clear_params="true">
    <param name="scene" value="$(arg scene)"/>
    <param name="duration" value="$(arg duration)" type="double" unless="$(eval arg('duration') == '')"/>
    <param name="seed" value="$(arg seed)" type="int" unless="$(eval arg('seed') == '')"/>
    <param name="real_time_factor" value="$(arg real_time_factor)" type="double"/>
    <param name="replicas" value="$(arg replicas)" type="int"/>
    <param name="samples_per_message" value="$(arg samples_per_message)" type="int"
           unless="$(eval arg('samples_per_message') == '')"/>
    <param name="summary_file" value="$(arg summary_file)"/>
    <param name="linger" value="$(arg linger)" type="double"/>
    <!-- The simulator writes the bag itself: it then holds every sample made, also after a
         Ctrl-C, which roslaunch sends to every node at once (a rosbag record beside it closed
         its bag before the last batches arrived). -->
    <param name="record" value="$(arg record)" type="bool"/>
    <param name="bag" value="$(arg bag)" if="$(arg record)"/>
    <param name="overwrite" value="$(arg overwrite)" type="bool"/>
    <!-- Stream only once the analyzer listens: it gets every sample. -->
    <param name="wait_for_subscribers" type="int" value="$(eval int(str(arg('analyzer')).lower() == 'true'))"/>
  </node>

  <include if="$(arg analyzer)" file="$(find granular_langevin)/launch/analyzer.launch">
    <arg name="analysis_file" value="$(arg analysis_file)"/>
    <arg name="replicas" value="$(arg replicas)"/>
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

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find granular_langevin)/config/rviz/granular.rviz"/>
  </group>
</launch>
