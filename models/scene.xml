<!--
  The patrol scene: floor, lights and cameras around patrol_robot (robot.xml).
  Obstacles, their C-space outlines and the path markers are added per scenario in code
  (patrolnav_mj.model) with mujoco.MjSpec.
-->
<mujoco model="patrol_scene">
  <include file="robot.xml"/>

  <statistic center="0 0 0" extent="8"/>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="-90" elevation="-60"/>
    <headlight diffuse="0.55 0.55 0.55" ambient="0.35 0.35 0.35" specular="0 0 0"/>
    <quality shadowsize="4096"/>
    <rgba haze="0.15 0.25 0.35 1"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.9 0.91 0.93" rgb2="0.87 0.88 0.91"
      width="512" height="512" mark="edge" markrgb="0.72 0.74 0.78"/>
    <material name="floor_grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.05"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0"
      width="512" height="512"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 12" dir="0 0 -1" directional="true" diffuse="0.6 0.6 0.6"
      castshadow="true"/>
    <light name="fill" pos="6 -6 8" dir="-0.5 0.5 -1" diffuse="0.25 0.25 0.25" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor_grid" condim="3"
      friction="1 0.005 0.0001"/>
    <!-- overview: placed per scenario on its content (patrolnav_mj.mujoco.scene._place_overview) -->
    <camera name="overview" pos="1 -4 15" xyaxes="1 0 0 0 0.94 0.342" fovy="45"/>
    <!-- static container of the scenario's obstacle geoms (added in code) -->
    <body name="obstacles"/>
  </worldbody>

  <sensor>
    <!-- number of contacts between the robot and any obstacle: a collision when > 0 -->
    <contact name="robot_obstacle_contacts" subtree1="base" body2="obstacles" data="found"/>
  </sensor>
</mujoco>
