<!-- A passenger car for vimu-sim: sprung chassis on four sliding suspension struts
     (spring + damper + bump stops), steerable front wheels, rear-wheel drive, brakes on all
     four wheels. SI units, angles in degrees (MuJoCo default).

     World frame: x = north, y = west, z = up (so NED = diag(1, -1, -1) * world); chassis
     frame x forward, y left, z up (so FRD = diag(1, -1, -1) * chassis). The chassis body
     origin is the vehicle reference point that lever arms are measured from.

     The road is not a geom in the world: each wheel touches its own infinite plane carried
     by a mocap body (road_fl ...), which the simulator moves every step to the road height
     and grade under that wheel (route elevation + ISO 8608 roughness of that wheel's track).
     Collision bits pair each wheel with its own plane only (wheel contype 1<<i, plane
     conaffinity 1<<i); nothing else collides. That gives an endless rough road at the cost
     of four sphere-plane contacts.

     vimu-sim inserts the IMU mounts (one site per sensor, rigid or the base of a compliant
     bracket that moves beside MuJoCo), the GNSS antenna site and their sensors at the two
     VIMU markers below.

     Timestep 1/600 s: the slowest physics rate that a 200 Hz IMU and the 1-20 Hz receivers
     divide whose statistics stay within about 2 % of 1 kHz's (docs/simulator.md, "Physics
     rate"); 1/400 s moved the gyro statistics by 3-5 %. The car's own modes (1.2 Hz body,
     12 Hz wheel hop, 9 Hz steering servo) are far below it. -->
<mujoco model="vimu_car">
  <option timestep="0.0016666666666666668" gravity="0 0 -9.81" integrator="implicitfast" cone="elliptic" impratio="20"/>
  <default>
    <geom contype="0" conaffinity="0" friction="1.0 0.005 0.0001"/>
    <default class="tire">
      <!-- Contact softness stands in for the tire. MuJoCo's contact is a spring-damper in
           acceleration units, omega = 1 / (d timeconst dampratio), zeta = dampratio (d the
           impedance, ~0.95): timeconst 0.14 s and dampratio 0.1 give a 12 Hz, lightly
           damped tire, so that road input reaches the hub as through a real tire rather
           than through a stiff, well-damped contact. -->
      <geom type="sphere" size="0.32" mass="22" solref="0.14 0.1" solimp="0.9 0.95 0.001"/>
    </default>
    <default class="strut">
      <!-- 24 kN/m per corner and 1.8 kN s/m: 1.2 Hz body bounce, damping ratio about 0.3 with
           the ~360 kg per corner. springref preloads the spring so that the static
           deflection under that load (0.147 m) leaves the strut near mid travel. -->
      <joint type="slide" axis="0 0 1" stiffness="24000" springref="0.147" damping="1800"
             range="-0.10 0.10" limited="true" solreflimit="0.01 1"/>
    </default>
  </default>
  <worldbody>
    <body name="road_fl" mocap="true" pos="1.35 0.78 0">
      <geom name="road_fl" type="plane" size="0 0 1" conaffinity="1"/>
    </body>
    <body name="road_fr" mocap="true" pos="1.35 -0.78 0">
      <geom name="road_fr" type="plane" size="0 0 1" conaffinity="2"/>
    </body>
    <body name="road_rl" mocap="true" pos="-1.35 0.78 0">
      <geom name="road_rl" type="plane" size="0 0 1" conaffinity="4"/>
    </body>
    <body name="road_rr" mocap="true" pos="-1.35 -0.78 0">
      <geom name="road_rr" type="plane" size="0 0 1" conaffinity="8"/>
    </body>

    <body name="chassis" pos="0 0 0.57">
      <freejoint name="root"/>
      <!-- Body shell and a front engine block: 1450 kg sprung, centre of mass slightly ahead
           of mid-wheelbase and 0.2 m above the reference point. -->
      <geom name="shell" type="box" size="2.2 0.85 0.3" pos="0 0 0.2" mass="1250"/>
      <geom name="engine" type="box" size="0.3 0.3 0.25" pos="1.5 0 0.1" mass="200"/>
      <site name="engine_mount" pos="1.5 0 0.1"/>
      <!--VIMU_MOUNTS-->

      <body name="hub_fl" pos="1.35 0.78 -0.25">
        <joint name="susp_fl" class="strut"/>
        <geom type="box" size="0.06 0.06 0.06" mass="12"/>
        <body name="knuckle_fl">
          <joint name="steer_fl" type="hinge" axis="0 0 1" range="-35 35" limited="true" damping="40"/>
          <geom type="box" size="0.03 0.03 0.03" mass="1"/>
          <body name="wheel_fl">
            <joint name="spin_fl" type="hinge" axis="0 1 0" damping="0.3"/>
            <geom name="wheel_fl" class="tire" contype="1"/>
          </body>
        </body>
      </body>
      <body name="hub_fr" pos="1.35 -0.78 -0.25">
        <joint name="susp_fr" class="strut"/>
        <geom type="box" size="0.06 0.06 0.06" mass="12"/>
        <body name="knuckle_fr">
          <joint name="steer_fr" type="hinge" axis="0 0 1" range="-35 35" limited="true" damping="40"/>
          <geom type="box" size="0.03 0.03 0.03" mass="1"/>
          <body name="wheel_fr">
            <joint name="spin_fr" type="hinge" axis="0 1 0" damping="0.3"/>
            <geom name="wheel_fr" class="tire" contype="2"/>
          </body>
        </body>
      </body>
      <body name="hub_rl" pos="-1.35 0.78 -0.25">
        <joint name="susp_rl" class="strut"/>
        <geom type="box" size="0.06 0.06 0.06" mass="13"/>
        <body name="wheel_rl">
          <joint name="spin_rl" type="hinge" axis="0 1 0" damping="0.3"/>
          <geom name="wheel_rl" class="tire" contype="4"/>
        </body>
      </body>
      <body name="hub_rr" pos="-1.35 -0.78 -0.25">
        <joint name="susp_rr" class="strut"/>
        <geom type="box" size="0.06 0.06 0.06" mass="13"/>
        <body name="wheel_rr">
          <joint name="spin_rr" type="hinge" axis="0 1 0" damping="0.3"/>
          <geom name="wheel_rr" class="tire" contype="8"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <!-- Steering servos (position control, implicit in implicitfast through the joint damping). -->
    <position name="steer_fl" joint="steer_fl" kp="3000" ctrlrange="-0.6 0.6"/>
    <position name="steer_fr" joint="steer_fr" kp="3000" ctrlrange="-0.6 0.6"/>
    <!-- Wheel torques: drive (rear) and brakes (all four), set by the speed controller. -->
    <motor name="torque_fl" joint="spin_fl" ctrlrange="-3000 3000"/>
    <motor name="torque_fr" joint="spin_fr" ctrlrange="-3000 3000"/>
    <motor name="torque_rl" joint="spin_rl" ctrlrange="-3000 3000"/>
    <motor name="torque_rr" joint="spin_rr" ctrlrange="-3000 3000"/>
  </actuator>
  <sensor>
    <!--VIMU_SENSORS-->
  </sensor>
</mujoco>
