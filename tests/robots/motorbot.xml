<!--
  motorbot: a test robot written independently of models/robot.xml (issue 25).
  Conventions that differ: torque motors (<motor>, the torque limit in ctrlrange, no velocity
  loop of their own) on damped wheel joints; capsule tyres along the hinge; a box chassis whose
  origin is 2 cm behind the axle; implicitfast at 2 ms.
  Known values: wheel radius 0.038 m, track 0.18 m (wheel centres y = +-0.09), wheel-speed limit
  half the no-load speed 0.3 / 0.006 = 50 rad/s: 25 rad/s; footprint: the chassis box corners
  hypot(0.12, 0.1) = 0.1562 m from the axle centre (the box half 0.11 x 0.1 around x = -0.01).
-->
<mujoco model="motorbot">
  <compiler angle="radian"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <worldbody>
    <body name="frame" pos="-0.02 0 0.038">
      <freejoint name="frame_free"/>
      <geom name="tray" type="box" size="0.11 0.1 0.02" pos="0.01 0 0.035" mass="1.5"/>
      <geom name="caster_f" type="sphere" size="0.01" pos="0.09 0 -0.025" friction="0 0 0"
        condim="1" priority="1" mass="0.02"/>
      <geom name="caster_r" type="sphere" size="0.01" pos="-0.07 0 -0.028" friction="0 0 0"
        condim="1" priority="1" mass="0.02"/>
      <body name="wheel_l" pos="0.02 0.09 0">
        <joint name="axle_l" type="hinge" axis="0 1 0" damping="0.006" armature="0.0001"/>
        <geom name="tyre_l" type="capsule" size="0.038 0.008" zaxis="0 1 0" mass="0.12"
          friction="1.2 0.01 0.001"/>
      </body>
      <body name="wheel_r" pos="0.02 -0.09 0">
        <joint name="axle_r" type="hinge" axis="0 1 0" damping="0.006" armature="0.0001"/>
        <geom name="tyre_r" type="capsule" size="0.038 0.008" zaxis="0 1 0" mass="0.12"
          friction="1.2 0.01 0.001"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="drive_l" joint="axle_l" ctrlrange="-0.3 0.3"/>
    <motor name="drive_r" joint="axle_r" ctrlrange="-0.3 0.3"/>
  </actuator>
</mujoco>
