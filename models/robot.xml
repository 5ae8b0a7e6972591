<!--
  patrol_robot: a small differential-drive robot (two driven wheels, two frictionless casters).
  The source of truth for the robot: its sizes equal controllers.scenario.config.RobotConfig's
  defaults (tested), and patrolnav_mj.mujoco.scene.apply_robot changes only the sizes a
  scenario's [robot] section sets, keeping the shape constants written here.
-->
<mujoco model="patrol_robot">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="patrol_robot">
      <default class="wheel">
        <joint type="hinge" axis="0 1 0" damping="0.0005" armature="0.0001"/>
        <!-- collision: an ellipsoid tyre touches the floor at one point, exactly track/2 out -->
        <geom type="ellipsoid" size="0.04 0.0125 0.04" mass="0.1" condim="3"
          friction="1.2 0.01 0.001" rgba="0.12 0.12 0.12 1" group="3"/>
        <velocity kv="1" ctrlrange="-50 50" forcerange="-0.25 0.25"/>
      </default>
      <default class="caster">
        <geom type="sphere" size="0.015" condim="1" friction="0 0 0" priority="1" mass="0.02"
          rgba="0.6 0.6 0.6 1"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom group="3"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="patrol_robot" pos="0 0 0.04">
      <freejoint name="base_free"/>
      <!-- centre of mass 2 cm behind the axle: the wheels carry about 3/4 of the weight -->
      <inertial pos="-0.02 0 0.03" mass="1.5" diaginertia="0.0058 0.0058 0.0108"/>
      <geom name="chassis" class="collision" type="cylinder" size="0.12 0.03" pos="0 0 0.03"
        rgba="0.16 0.38 0.71 1"/>
      <geom name="chassis_visual" class="visual" type="cylinder" size="0.12 0.03" pos="0 0 0.03"
        rgba="0.16 0.38 0.71 1"/>
      <geom name="chassis_top" class="visual" type="cylinder" size="0.1 0.002" pos="0 0 0.061"
        rgba="0.9 0.9 0.92 1"/>
      <geom name="nose" class="visual" type="box" size="0.03 0.015 0.004" pos="0.08 0 0.064"
        rgba="0.95 0.75 0.1 1"/>
      <!-- casters at 0.7 R; the front one rides 3 mm above the floor: it only catches pitching.
        The positions are the exact doubles of 0.7 * 0.12 and 0.015 - 0.04 + 0.003, the model
        earlier releases simulated, so the paper scenarios' trajectories stay bit for bit. -->
      <geom name="front_caster" class="caster" pos="0.08399999999999999 0 -0.022000000000000002"/>
      <geom name="rear_caster" class="caster" pos="-0.08399999999999999 0 -0.025"/>
      <site name="axle_center" pos="0 0 0" size="0.01" rgba="1 1 1 1" group="4"/>
      <site name="control_point" pos="0.06 0 0.07" size="0.012" rgba="1 0.2 0.1 1"/>
      <!-- chase: rides with the robot, 0.8 m behind and 0.45 m above the axle, looking at it
        (targetbody: the view turns with the heading, its horizon stays level) -->
      <camera name="chase" mode="targetbody" target="base" pos="-0.8 0 0.45" fovy="50"/>
      <!-- follow: tracks the robot from a fixed bearing (south, 2.5 m away, 38 deg down) -->
      <camera name="follow" mode="track" pos="0 -2 1.57" xyaxes="1 0 0 0 0.617 0.787"/>
      <body name="left_wheel" pos="0 0.1 0">
        <joint name="left_wheel_hinge" class="wheel"/>
        <geom name="left_wheel_tyre" class="wheel"/>
        <!-- what the eye sees: a tyre 4 cm wide whose outer 1.5 cm stick out of the
          chassis (inside the 2 cm margin kept from obstacles) and a light spoke that shows it
          turn; visual only (no contact, no mass: the tyre above is what is simulated) -->
        <geom name="left_wheel_visual" class="visual" type="cylinder" size="0.04 0.02"
          pos="0 0.015 0" zaxis="0 1 0" rgba="0.12 0.12 0.12 1"/>
        <geom name="left_wheel_spoke" class="visual" type="box" size="0.032 0.002 0.006"
          pos="0 0.0355 0" rgba="0.78 0.8 0.84 1"/>
      </body>
      <body name="right_wheel" pos="0 -0.1 0">
        <joint name="right_wheel_hinge" class="wheel"/>
        <geom name="right_wheel_tyre" class="wheel"/>
        <!-- what the eye sees: a tyre 4 cm wide whose outer 1.5 cm stick out of the
          chassis (inside the 2 cm margin kept from obstacles) and a light spoke that shows it
          turn; visual only (no contact, no mass: the tyre above is what is simulated) -->
        <geom name="right_wheel_visual" class="visual" type="cylinder" size="0.04 0.02"
          pos="0 -0.015 0" zaxis="0 1 0" rgba="0.12 0.12 0.12 1"/>
        <geom name="right_wheel_spoke" class="visual" type="box" size="0.032 0.002 0.006"
          pos="0 -0.0355 0" rgba="0.78 0.8 0.84 1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="left_motor" class="wheel" joint="left_wheel_hinge"/>
    <velocity name="right_motor" class="wheel" joint="right_wheel_hinge"/>
  </actuator>

  <sensor>
    <jointvel name="left_wheel_speed" joint="left_wheel_hinge"/>
    <jointvel name="right_wheel_speed" joint="right_wheel_hinge"/>
    <framepos name="control_point_pos" objtype="site" objname="control_point"/>
    <framexaxis name="base_heading" objtype="body" objname="base"/>
    <framelinvel name="base_velocity" objtype="body" objname="base"/>
  </sensor>
</mujoco>
