<!-- A four-wheeled car on flat ground with one IMU site, for the native-stack smoke run.
     MuJoCo world frame: x forward at start, z up. -->
<mujoco model="smoke_car">
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>
  <default>
    <joint damping="0.01"/>
    <geom friction="1.0 0.005 0.0001"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="200 200 0.1"/>
    <body name="chassis" pos="0 0 0.45">
      <freejoint name="root"/>
      <geom name="hull" type="box" size="1.6 0.8 0.25" mass="1200"/>
      <site name="imu" pos="0.2 0 0.1"/>
      <body name="wheel_fl" pos="1.2 0.9 -0.15">
        <joint name="fl" type="hinge" axis="0 1 0"/>
        <geom type="cylinder" size="0.32 0.1" euler="90 0 0" mass="20"/>
      </body>
      <body name="wheel_fr" pos="1.2 -0.9 -0.15">
        <joint name="fr" type="hinge" axis="0 1 0"/>
        <geom type="cylinder" size="0.32 0.1" euler="90 0 0" mass="20"/>
      </body>
      <body name="wheel_rl" pos="-1.2 0.9 -0.15">
        <joint name="rl" type="hinge" axis="0 1 0"/>
        <geom type="cylinder" size="0.32 0.1" euler="90 0 0" mass="20"/>
      </body>
      <body name="wheel_rr" pos="-1.2 -0.9 -0.15">
        <joint name="rr" type="hinge" axis="0 1 0"/>
        <geom type="cylinder" size="0.32 0.1" euler="90 0 0" mass="20"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="drive_rl" joint="rl" gear="1" ctrlrange="-400 400"/>
    <motor name="drive_rr" joint="rr" gear="1" ctrlrange="-400 400"/>
  </actuator>
  <sensor>
    <accelerometer name="imu_acc" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
  </sensor>
</mujoco>
