<!-- Replay a recorded bag with its simulated clock (into the analyzer, once it exists).
     roslaunch granular_langevin replay.launch bag:=RUN.bag [rate:=1] -->
<launch>
  <arg name="bag"/>
  <arg name="rate" default="1"/>
  <param name="/use_sim_time" value="true"/>
  <node pkg="rosbag" type="play" name="play" output="screen" required="true"
        args="--clock --rate $(arg rate) $(arg bag)"/>
</launch>
