<!--
  sideways: a test robot written independently of models/robot.xml (issue 25).
  Conventions that differ: it drives along -y of its base; its wheels turn about x, the two
  hinges mirrored (the left about +x, the right about -x: a positive command spins it in place,
  so the heading must be given, robot.forward = "-y"); its velocity actuators have gear 2;
  its collision geoms are contype 0 / conaffinity 1; angles in degrees (an euler tilt of the
  wheels' cylinders); its own floor; Euler at 5 ms with few solver iterations; a visual mesh
  given inline; sensors named its own way; no site at an offset point.
  Known values: wheel radius 0.05 m, track 0.24 m (wheels at x = +-0.12), axle centre 0.01 m
  behind (+y) the base origin, footprint 0.14 m (the chassis box corners 0.11 x 0.08 around
  the axle centre plus nothing farther), wheel-speed limit 40 / 2 = 20 rad/s.
-->
<mujoco model="sideways">
  <option timestep="0.005" integrator="Euler" iterations="20" ls_iterations="10"/>
  <asset>
    <mesh name="hood" vertex="-0.06 -0.05 0  0.06 -0.05 0  0 0.06 0  0 0 0.03"/>
  </asset>
  <default>
    <geom contype="0" conaffinity="1" friction="1.1 0.01 0.001"/>
    <default class="tyre">
      <geom type="cylinder" size="0.05 0.015" mass="0.15"/>
      <joint type="hinge" damping="0.001" armature="0.0002"/>
    </default>
  </default>
  <worldbody>
    <geom name="lab_floor" type="plane" size="5 5 0.1" contype="1" conaffinity="1"/>
    <light name="lab_light" pos="0 0 3"/>
    <body name="chassis_link" pos="0.3 0.2 0.05">
      <freejoint name="root"/>
      <geom name="deck" type="box" size="0.08 0.11 0.02" pos="0 0.01 0.03" mass="1.6"/>
      <geom name="hood_visual" type="mesh" mesh="hood" pos="0 0 0.05" contype="0" conaffinity="0"
        density="0"/>
      <geom name="skid" type="sphere" size="0.02" pos="0 -0.08 -0.03" friction="0 0 0"
        condim="1" priority="1" mass="0.05"/>
      <geom name="tail_skid" type="sphere" size="0.02" pos="0 0.1 -0.027" friction="0 0 0"
        condim="1" priority="1" mass="0.05"/>
      <body name="port_wheel" pos="0.12 0.01 0">
        <joint name="port_axle" class="tyre" axis="1 0 0"/>
        <geom name="port_tyre" class="tyre" euler="0 90 0"/>
      </body>
      <body name="starboard_wheel" pos="-0.12 0.01 0">
        <joint name="starboard_axle" class="tyre" axis="-1 0 0"/>
        <geom name="starboard_tyre" class="tyre" euler="0 90 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="port_drive" joint="port_axle" kv="0.1" gear="2" ctrlrange="-40 40"
      forcelimited="true" forcerange="-0.2 0.2"/>
    <velocity name="starboard_drive" joint="starboard_axle" kv="0.1" gear="2" ctrlrange="-40 40"
      forcelimited="true" forcerange="-0.2 0.2"/>
  </actuator>
  <sensor>
    <jointvel name="port_rate" joint="port_axle"/>
    <jointvel name="starboard_rate" joint="starboard_axle"/>
  </sensor>
</mujoco>
