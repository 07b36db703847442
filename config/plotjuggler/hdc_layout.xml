<?xml version='1.0' encoding='UTF-8'?>
<!-- fuzzy_hdc_ros: alpha-cut bands of hdc_node (K = 11, root namespace). Curve names
     are PlotJuggler's /topic/data[i]: index 2k = lower, 2k+1 = upper bound of level
     r_k = k/10 (0, 1: support; 10, 11: r = 0.5; 20, 21: core). docs/INTERFACE.md. -->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab containers="1" tab_name="fuzzy_hdc">
   <Container>
    <DockSplitter orientation="-" sizes="0.2;0.2;0.2;0.2;0.2" count="5">
     <DockArea name="position (m)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/position/data[0]" color="#9ecae1"/>
       <curve name="/position/data[1]" color="#9ecae1"/>
       <curve name="/position/data[10]" color="#3182bd"/>
       <curve name="/position/data[11]" color="#3182bd"/>
       <curve name="/position/data[20]" color="#08306b"/>
       <curve name="/position/data[21]" color="#08306b"/>
      </plot>
     </DockArea>
     <DockArea name="velocity (m/s)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/velocity/data[0]" color="#9ecae1"/>
       <curve name="/velocity/data[1]" color="#9ecae1"/>
       <curve name="/velocity/data[10]" color="#3182bd"/>
       <curve name="/velocity/data[11]" color="#3182bd"/>
       <curve name="/velocity/data[20]" color="#08306b"/>
       <curve name="/velocity/data[21]" color="#08306b"/>
      </plot>
     </DockArea>
     <DockArea name="pressure_a (Pa)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/pressure_a/data[0]" color="#9ecae1"/>
       <curve name="/pressure_a/data[1]" color="#9ecae1"/>
       <curve name="/pressure_a/data[10]" color="#3182bd"/>
       <curve name="/pressure_a/data[11]" color="#3182bd"/>
       <curve name="/pressure_a/data[20]" color="#08306b"/>
       <curve name="/pressure_a/data[21]" color="#08306b"/>
      </plot>
     </DockArea>
     <DockArea name="pressure_b (Pa)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/pressure_b/data[0]" color="#9ecae1"/>
       <curve name="/pressure_b/data[1]" color="#9ecae1"/>
       <curve name="/pressure_b/data[10]" color="#3182bd"/>
       <curve name="/pressure_b/data[11]" color="#3182bd"/>
       <curve name="/pressure_b/data[20]" color="#08306b"/>
       <curve name="/pressure_b/data[21]" color="#08306b"/>
      </plot>
     </DockArea>
     <DockArea name="applied_valve_voltage (1)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/applied_valve_voltage/data" color="#d62728"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="DataLoad MCAP"/>
  <plugin ID="ROS2 Topic Subscriber">
   <selected_topics>
    <topic name="/position"/>
    <topic name="/velocity"/>
    <topic name="/pressure_a"/>
    <topic name="/pressure_b"/>
    <topic name="/applied_valve_voltage"/>
    <topic name="/valve_voltage"/>
    <topic name="/diagnostics"/>
   </selected_topics>
  </plugin>
 </Plugins>
 <customMathEquations/>
 <snippets/>
</root>
