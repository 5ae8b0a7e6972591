<!--
  backwards: a test robot written independently of models/robot.xml (issue 25).
  Conventions that differ: it drives along +y of its base; its wheels are ellipsoids turning
  about +x with actuators of gear -1 (a positive command turns them about -x, which rolls the
  robot along +y); the implicit integrator at 4 ms with 8 solver iterations; a cylinder chassis
  whose origin is 1 cm above the axle; the
  rear ball rides on the floor, the front one 3 mm above it.
  Known values: wheel radius 0.045 m, track 0.22 m (wheel centres x = +-0.11), footprint 0.13 m
  (the chassis radius), wheel-speed limit 35 rad/s.
-->
<mujoco model="backwards">
  <compiler angle="radian"/>
  <option timestep="0.004" integrator="implicit" iterations="8"/>
  <worldbody>
    <body name="body" pos="0 0 0.055">
      <freejoint name="float"/>
      <geom name="drum" type="cylinder" size="0.13 0.025" pos="0 0 0.02" mass="1.4"/>
      <geom name="front_ball" type="sphere" size="0.012" pos="0 0.09 -0.04" friction="0 0 0"
        condim="1" priority="1" mass="0.02"/>
      <geom name="rear_ball" type="sphere" size="0.012" pos="0 -0.09 -0.043" friction="0 0 0"
        condim="1" priority="1" mass="0.02"/>
      <body name="w_a" pos="0.11 0 -0.01">
        <joint name="hinge_a" type="hinge" axis="1 0 0" damping="0.0005" armature="0.0001"/>
        <geom name="tyre_a" type="ellipsoid" size="0.012 0.045 0.045" mass="0.1" friction="1.2 0.01 0.001"/>
      </body>
      <body name="w_b" pos="-0.11 0 -0.01">
        <joint name="hinge_b" type="hinge" axis="1 0 0" damping="0.0005" armature="0.0001"/>
        <geom name="tyre_b" type="ellipsoid" size="0.012 0.045 0.045" mass="0.1" friction="1.2 0.01 0.001"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="motor_a" joint="hinge_a" gear="-1" kv="1" ctrlrange="-35 35" forcerange="-0.25 0.25"/>
    <velocity name="motor_b" joint="hinge_b" gear="-1" kv="1" ctrlrange="-35 35" forcerange="-0.25 0.25"/>
  </actuator>
</mujoco>
