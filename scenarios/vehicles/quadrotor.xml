<!-- A 2.6 kg survey quadrotor (X layout, 0.25 m arms) for vimu-sim. Frames as in car.xml:
     world x = north, y = west, z = up; body x forward, y left, z up; the body origin is the
     vehicle reference point. Rotor i pushes along its site's z axis with a yaw reaction
     torque of 0.016 N m per N (sign by spin direction). vimu-sim adds rotor imbalance
     forces at the rotor speed, the IMU mounts and the antenna at the VIMU markers. -->
<mujoco model="vimu_quadrotor">
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>
  <default>
    <geom contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 1" contype="1" conaffinity="1" friction="1 0.005 0.0001"/>
    <body name="chassis" pos="0 0 0.16">
      <freejoint name="root"/>
      <geom name="frame" type="box" size="0.12 0.12 0.04" mass="1.7"/>
      <geom name="payload" type="box" size="0.08 0.06 0.05" pos="0 0 -0.09" mass="0.5"/>
      <geom type="capsule" fromto="0.04 0.04 0 0.25 0.25 0" size="0.012" mass="0.08"/>
      <geom type="capsule" fromto="-0.04 0.04 0 -0.25 0.25 0" size="0.012" mass="0.08"/>
      <geom type="capsule" fromto="-0.04 -0.04 0 -0.25 -0.25 0" size="0.012" mass="0.08"/>
      <geom type="capsule" fromto="0.04 -0.04 0 0.25 -0.25 0" size="0.012" mass="0.08"/>
      <!-- Landing skids: the only geoms that touch the ground. -->
      <geom type="sphere" pos="0.12 0.12 -0.15" size="0.012" mass="0.02" contype="1" conaffinity="1"/>
      <geom type="sphere" pos="-0.12 0.12 -0.15" size="0.012" mass="0.02" contype="1" conaffinity="1"/>
      <geom type="sphere" pos="-0.12 -0.12 -0.15" size="0.012" mass="0.02" contype="1" conaffinity="1"/>
      <geom type="sphere" pos="0.12 -0.12 -0.15" size="0.012" mass="0.02" contype="1" conaffinity="1"/>
      <site name="rotor_0" pos="0.25 0.25 0.03"/>
      <site name="rotor_1" pos="-0.25 0.25 0.03"/>
      <site name="rotor_2" pos="-0.25 -0.25 0.03"/>
      <site name="rotor_3" pos="0.25 -0.25 0.03"/>
      <!--VIMU_MOUNTS-->
    </body>
  </worldbody>
  <actuator>
    <motor name="rotor_0" site="rotor_0" gear="0 0 1 0 0 0.016" ctrlrange="0 20"/>
    <motor name="rotor_1" site="rotor_1" gear="0 0 1 0 0 -0.016" ctrlrange="0 20"/>
    <motor name="rotor_2" site="rotor_2" gear="0 0 1 0 0 0.016" ctrlrange="0 20"/>
    <motor name="rotor_3" site="rotor_3" gear="0 0 1 0 0 -0.016" ctrlrange="0 20"/>
  </actuator>
  <sensor>
    <!--VIMU_SENSORS-->
  </sensor>
</mujoco>
