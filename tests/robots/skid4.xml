<!--
  skid4: a four-wheel skid-steer test robot written independently of models/robot.xml (issue 25).
  Conventions that differ: four driven wheels, two a side; <general> actuators set up as velocity
  servos (biasprm = 0 0 -kv); the base origin is the chassis centre, 3 cm above the axle centre
  and 2 cm ahead of it; implicitfast at 1 ms with elliptic friction cones; no casters.
  Known values: wheel radius 0.035 m (spheres), track 0.2 m (wheel centres y = +-0.1), the axle
  centre 0.02 m behind the base origin, wheel base 0.12 m (x = -0.08, +0.04 from the base origin),
  footprint: the front wheels reach farthest, 0.035 + hypot(0.06, 0.1) = 0.15162 m from the axle
  centre (the chassis box corners: hypot(0.11, 0.08) = 0.136 m); wheel-speed limit 30 rad/s.
-->
<mujoco model="skid4">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="2"/>
  <default>
    <default class="wheel">
      <joint type="hinge" axis="0 1 0" damping="0.0005"/>
      <geom type="sphere" size="0.035" mass="0.08" friction="1.0 0.01 0.001"/>
      <general gaintype="fixed" biastype="affine" gainprm="0.6" biasprm="0 0 -0.6"
        ctrllimited="true" ctrlrange="-30 30" forcelimited="true" forcerange="-0.2 0.2"/>
    </default>
  </default>
  <worldbody>
    <body name="hull" pos="0 0 0.065">
      <freejoint/>
      <geom name="hull_box" type="box" size="0.09 0.08 0.025" pos="0 0 0.005" mass="1.8"/>
      <body name="fl" pos="0.04 0.1 -0.03"><joint name="fl_j" class="wheel"/><geom class="wheel"/></body>
      <body name="rl" pos="-0.08 0.1 -0.03"><joint name="rl_j" class="wheel"/><geom class="wheel"/></body>
      <body name="fr" pos="0.04 -0.1 -0.03"><joint name="fr_j" class="wheel"/><geom class="wheel"/></body>
      <body name="rr" pos="-0.08 -0.1 -0.03"><joint name="rr_j" class="wheel"/><geom class="wheel"/></body>
    </body>
  </worldbody>
  <actuator>
    <general name="fl_m" class="wheel" joint="fl_j"/>
    <general name="rl_m" class="wheel" joint="rl_j"/>
    <general name="fr_m" class="wheel" joint="fr_j"/>
    <general name="rr_m" class="wheel" joint="rr_j"/>
  </actuator>
</mujoco>
