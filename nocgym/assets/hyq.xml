<mujoco model="hyq">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.4 0.4 0.4"/>
    <map znear="0.01"/>
  </visual>
  <default>
    <default class="/"/>
  </default>
  <asset>
    <texture name="sky" class="/" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.85" rgb2="0.95 0.97 1" width="256" height="256"/>
    <texture name="grid" class="/" type="2d" builtin="checker" rgb1="0.6 0.62 0.66" rgb2="0.45 0.47 0.52" width="512" height="512"/>
    <material name="grid" class="/" texture="grid" texrepeat="10 10"/>
  </asset>
  <worldbody>
    <light name="top" class="/" pos="0 0 6" dir="0 0 -1" cutoff="70" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" class="/" type="plane" contype="1" conaffinity="2" size="10 10 0.1" material="grid" friction="1 0.005 0.0001"/>
    <body name="plank" pos="0 0 -1" mocap="true">
      <geom name="plank" class="/" type="box" contype="1" conaffinity="2" size="0.15 0.1 0.025" friction="1 0.005 0.0001" rgba="0.65 0.45 0.25 1"/>
    </body>
    <body name="goal" pos="0 0 0" mocap="true">
      <geom name="goal" class="/" type="cylinder" contype="0" conaffinity="0" group="2" size="0.1 0.002" rgba="0.1 0.75 0.25 0.45"/>
      <geom name="goal_heading" class="/" type="capsule" contype="0" conaffinity="0" group="2" size="0.015" fromto="0 0 0.01 0.3 0 0.01" rgba="0.05 0.45 0.15 0.9"/>
    </body>
    <body name="push" pos="0 0 -1" mocap="true">
      <geom name="push" class="/" type="capsule" contype="0" conaffinity="0" group="2" size="0.02" fromto="-0.6 0 0 -0.2 0 0" rgba="0.9 0.1 0.1 0.9"/>
    </body>
    <body name="trunk" pos="0 0 0">
      <freejoint name="root"/>
      <inertial pos="0.0560691322105 0.0214936826151 0.00360811410003" mass="60.978001" fullinertia="1.57276616976 8.50274403368 9.19648734653 0.0284661860048 -0.20353938133 -0.00442432391985"/>
      <geom name="trunk" class="/" type="box" contype="2" conaffinity="1" size="0.47 0.17 0.08" friction="1 0.005 0.0001" pos="0 0 0" rgba="0.75 0.75 0.78 1"/>
      <site name="base" class="/" pos="0 0 0" size="0.01"/>
      <site name="trunk_touch" class="/" type="box" pos="0 0 0" size="0.48 0.18 0.09" rgba="0 0 0 0"/>
      <site name="imu" class="/" pos="0.29 0 0.0999214" size="0.015"/>
      <camera name="track" class="/" fovy="45" pos="0.6 -1.9 0.7" xyaxes="0.954 0.301 0 -0.101 0.321 0.942" mode="trackcom"/>
      <body name="lf_haa_link" pos="0.3735 0.207 0" quat="-7.3123010772e-14 -0.707106781185 -7.31230107717e-14 0.707106781188">
        <joint name="lf_haa_joint" class="/" type="hinge" axis="0 0 1" limited="true" range="-1.2217304764 0.436332312999" damping="0.1"/>
        <inertial pos="0.04263 0 0.16931" mass="2.93" fullinertia="0.05071 0.05486 0.00571 -4e-05 -0.00159 -5e-05"/>
        <body name="lf_hfe_link" pos="0.08 0 0" quat="0.707106781188 0.707106781185 0 0">
          <joint name="lf_hfe_joint" class="/" type="hinge" axis="0 0 1" limited="true" range="-0.872664625997 1.2217304764" damping="0.1"/>
          <inertial pos="0.15074 -0.02625 0" mass="2.638" fullinertia="0.00368 0.02719 0.02811 -0.00302 0.0001 2e-05"/>
          <body name="lf_kfe_link" pos="0.35 0 0" quat="1 0 0 0">
            <joint name="lf_kfe_joint" class="/" type="hinge" axis="0 0 1" limited="true" range="-2.44346095279 -0.349065850399" damping="0.1"/>
            <inertial pos="0.125400250397 3.99999545971e-05 -9.99998864928e-05" mass="0.881001" fullinertia="0.000471000000012 0.0125610486643 0.0123310486643 6.1000008824e-05 -1.100002206e-05 -9.9999999601e-07"/>
            <geom name="lf_kfe_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.02" friction="1 0.005 0.0001" fromto="0 0 0 0.32425 0 0" rgba="0.15 0.15 0.18 1"/>
            <geom name="lf_foot" class="/" type="sphere" contype="2" conaffinity="1" size="0.02175" friction="1 0.005 0.0001" pos="0.346 0 0" rgba="0.1 0.1 0.1 1"/>
            <site name="lf_foot" class="/" pos="0.346 0 0" quat="0.500000000002 0.5 -0.499999999998 -0.5" size="0.01"/>
            <site name="lf_touch" class="/" type="sphere" pos="0.346 0 0" size="0.0271875" rgba="0 0 0 0"/>
          </body>
          <geom name="lf_hfe_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.04" friction="1 0.005 0.0001" fromto="0 0 0 0.35 0 0" rgba="0.15 0.15 0.18 1"/>
        </body>
        <geom name="lf_haa_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.045" friction="1 0.005 0.0001" fromto="0 0 0 0.08 0 0" rgba="0.75 0.75 0.78 1"/>
      </body>
      <body name="lh_haa_link" pos="-0.3735 0.207 0" quat="-7.3123010772e-14 -0.707106781185 -7.31230107717e-14 0.707106781188">
        <joint name="lh_haa_joint" class="/" type="hinge" axis="0 0 1" limited="true" range="-1.2217304764 0.436332312999" damping="0.1"/>
        <inertial pos="0.04263 0 -0.16931" mass="2.93" fullinertia="0.05071 0.05486 0.00571 4e-05 0.00159 -5e-05"/>
        <body name="lh_hfe_link" pos="0.08 0 0" quat="0.707106781188 0.707106781185 0 0">
          <joint name="lh_hfe_joint" class="/" type="hinge" axis="0 0 1" limited="true" range="-1.2217304764 0.872664625997" damping="0.1"/>
          <inertial pos="0.15074 0.02625 0" mass="2.638" fullinertia="0.00368 0.02719 0.02811 0.00302 -0.0001 2e-05"/>
          <body name="lh_kfe_link" pos="0.35 0 0" quat="1 0 0 0">
            <joint name="lh_kfe_joint" class="/" type="hinge" axis="0 0 1" limited="true" range="0.349065850399 2.44346095279" damping="0.1"/>
            <inertial pos="0.125400250397 -3.99999545971e-05 9.99998864928e-05" mass="0.881001" fullinertia="0.000471000000012 0.0125610486643 0.0123310486643 -5.9000008824e-05 9.00002205998e-06 -9.9999999601e-07"/>
            <geom name="lh_kfe_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.02" friction="1 0.005 0.0001" fromto="0 0 0 0.32425 0 0" rgba="0.15 0.15 0.18 1"/>
            <geom name="lh_foot" class="/" type="sphere" contype="2" conaffinity="1" size="0.02175" friction="1 0.005 0.0001" pos="0.346 0 0" rgba="0.1 0.1 0.1 1"/>
            <site name="lh_foot" class="/" pos="0.346 0 0" quat="0.500000000002 0.5 -0.499999999998 -0.5" size="0.01"/>
            <site name="lh_touch" class="/" type="sphere" pos="0.346 0 0" size="0.0271875" rgba="0 0 0 0"/>
          </body>
          <geom name="lh_hfe_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.04" friction="1 0.005 0.0001" fromto="0 0 0 0.35 0 0" rgba="0.15 0.15 0.18 1"/>
        </body>
        <geom name="lh_haa_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.045" friction="1 0.005 0.0001" fromto="0 0 0 0.08 0 0" rgba="0.75 0.75 0.78 1"/>
      </body>
      <body name="rf_haa_link" pos="0.3735 -0.207 0" quat="0.707106781188 0 0.707106781185 0">
        <joint name="rf_haa_joint" class="/" type="hinge" axis="0 0 1" limited="true" range="-1.2217304764 0.436332312999" damping="0.1"/>
        <inertial pos="0.04263 0 -0.16931" mass="2.93" fullinertia="0.05071 0.05486 0.00571 4e-05 0.00159 -5e-05"/>
        <body name="rf_hfe_link" pos="0.08 0 0" quat="0.707106781188 -0.707106781185 0 0">
          <joint name="rf_hfe_joint" class="/" type="hinge" axis="0 0 1" limited="true" range="-0.872664625997 1.2217304764" damping="0.1"/>
          <inertial pos="0.15074 -0.02625 0" mass="2.638" fullinertia="0.00368 0.02719 0.02811 -0.00302 0.0001 2e-05"/>
          <body name="rf_kfe_link" pos="0.35 0 0" quat="1 0 0 0">
            <joint name="rf_kfe_joint" class="/" type="hinge" axis="0 0 1" limited="true" range="-2.44346095279 -0.349065850399" damping="0.1"/>
            <inertial pos="0.125400250397 3.99999545971e-05 -9.99998864928e-05" mass="0.881001" fullinertia="0.000471000000012 0.0125610486643 0.0123310486643 6.1000008824e-05 -1.100002206e-05 -9.9999999601e-07"/>
            <geom name="rf_kfe_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.02" friction="1 0.005 0.0001" fromto="0 0 0 0.32425 0 0" rgba="0.15 0.15 0.18 1"/>
            <geom name="rf_foot" class="/" type="sphere" contype="2" conaffinity="1" size="0.02175" friction="1 0.005 0.0001" pos="0.346 0 0" rgba="0.1 0.1 0.1 1"/>
            <site name="rf_foot" class="/" pos="0.346 0 0" quat="0.500000000002 0.5 -0.499999999998 -0.5" size="0.01"/>
            <site name="rf_touch" class="/" type="sphere" pos="0.346 0 0" size="0.0271875" rgba="0 0 0 0"/>
          </body>
          <geom name="rf_hfe_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.04" friction="1 0.005 0.0001" fromto="0 0 0 0.35 0 0" rgba="0.15 0.15 0.18 1"/>
        </body>
        <geom name="rf_haa_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.045" friction="1 0.005 0.0001" fromto="0 0 0 0.08 0 0" rgba="0.75 0.75 0.78 1"/>
      </body>
      <body name="rh_haa_link" pos="-0.3735 -0.207 0" quat="0.707106781188 0 0.707106781185 0">
        <joint name="rh_haa_joint" class="/" type="hinge" axis="0 0 1" limited="true" range="-1.2217304764 0.436332312999" damping="0.1"/>
        <inertial pos="0.04263 0 0.16931" mass="2.93" fullinertia="0.05071 0.05486 0.00571 -4e-05 -0.00159 -5e-05"/>
        <body name="rh_hfe_link" pos="0.08 0 0" quat="0.707106781188 -0.707106781185 0 0">
          <joint name="rh_hfe_joint" class="/" type="hinge" axis="0 0 1" limited="true" range="-1.2217304764 0.872664625997" damping="0.1"/>
          <inertial pos="0.15074 0.02625 0" mass="2.638" fullinertia="0.00368 0.02719 0.02811 0.00302 -0.0001 2e-05"/>
          <body name="rh_kfe_link" pos="0.35 0 0" quat="1 0 0 0">
            <joint name="rh_kfe_joint" class="/" type="hinge" axis="0 0 1" limited="true" range="0.349065850399 2.44346095279" damping="0.1"/>
            <inertial pos="0.125400250397 -3.99999545971e-05 9.99998864928e-05" mass="0.881001" fullinertia="0.000471000000012 0.0125610486643 0.0123310486643 -5.9000008824e-05 9.00002205998e-06 -9.9999999601e-07"/>
            <geom name="rh_kfe_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.02" friction="1 0.005 0.0001" fromto="0 0 0 0.32425 0 0" rgba="0.15 0.15 0.18 1"/>
            <geom name="rh_foot" class="/" type="sphere" contype="2" conaffinity="1" size="0.02175" friction="1 0.005 0.0001" pos="0.346 0 0" rgba="0.1 0.1 0.1 1"/>
            <site name="rh_foot" class="/" pos="0.346 0 0" quat="0.500000000002 0.5 -0.499999999998 -0.5" size="0.01"/>
            <site name="rh_touch" class="/" type="sphere" pos="0.346 0 0" size="0.0271875" rgba="0 0 0 0"/>
          </body>
          <geom name="rh_hfe_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.04" friction="1 0.005 0.0001" fromto="0 0 0 0.35 0 0" rgba="0.15 0.15 0.18 1"/>
        </body>
        <geom name="rh_haa_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.045" friction="1 0.005 0.0001" fromto="0 0 0 0.08 0 0" rgba="0.75 0.75 0.78 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="lf_haa_joint" class="/" gear="1" joint="lf_haa_joint"/>
    <motor name="lf_hfe_joint" class="/" gear="1" joint="lf_hfe_joint"/>
    <motor name="lf_kfe_joint" class="/" gear="1" joint="lf_kfe_joint"/>
    <motor name="lh_haa_joint" class="/" gear="1" joint="lh_haa_joint"/>
    <motor name="lh_hfe_joint" class="/" gear="1" joint="lh_hfe_joint"/>
    <motor name="lh_kfe_joint" class="/" gear="1" joint="lh_kfe_joint"/>
    <motor name="rf_haa_joint" class="/" gear="1" joint="rf_haa_joint"/>
    <motor name="rf_hfe_joint" class="/" gear="1" joint="rf_hfe_joint"/>
    <motor name="rf_kfe_joint" class="/" gear="1" joint="rf_kfe_joint"/>
    <motor name="rh_haa_joint" class="/" gear="1" joint="rh_haa_joint"/>
    <motor name="rh_hfe_joint" class="/" gear="1" joint="rh_hfe_joint"/>
    <motor name="rh_kfe_joint" class="/" gear="1" joint="rh_kfe_joint"/>
  </actuator>
  <sensor>
    <jointpos name="lf_haa_joint_pos" joint="lf_haa_joint"/>
    <jointpos name="lf_hfe_joint_pos" joint="lf_hfe_joint"/>
    <jointpos name="lf_kfe_joint_pos" joint="lf_kfe_joint"/>
    <jointpos name="lh_haa_joint_pos" joint="lh_haa_joint"/>
    <jointpos name="lh_hfe_joint_pos" joint="lh_hfe_joint"/>
    <jointpos name="lh_kfe_joint_pos" joint="lh_kfe_joint"/>
    <jointpos name="rf_haa_joint_pos" joint="rf_haa_joint"/>
    <jointpos name="rf_hfe_joint_pos" joint="rf_hfe_joint"/>
    <jointpos name="rf_kfe_joint_pos" joint="rf_kfe_joint"/>
    <jointpos name="rh_haa_joint_pos" joint="rh_haa_joint"/>
    <jointpos name="rh_hfe_joint_pos" joint="rh_hfe_joint"/>
    <jointpos name="rh_kfe_joint_pos" joint="rh_kfe_joint"/>
    <jointvel name="lf_haa_joint_vel" joint="lf_haa_joint"/>
    <jointvel name="lf_hfe_joint_vel" joint="lf_hfe_joint"/>
    <jointvel name="lf_kfe_joint_vel" joint="lf_kfe_joint"/>
    <jointvel name="lh_haa_joint_vel" joint="lh_haa_joint"/>
    <jointvel name="lh_hfe_joint_vel" joint="lh_hfe_joint"/>
    <jointvel name="lh_kfe_joint_vel" joint="lh_kfe_joint"/>
    <jointvel name="rf_haa_joint_vel" joint="rf_haa_joint"/>
    <jointvel name="rf_hfe_joint_vel" joint="rf_hfe_joint"/>
    <jointvel name="rf_kfe_joint_vel" joint="rf_kfe_joint"/>
    <jointvel name="rh_haa_joint_vel" joint="rh_haa_joint"/>
    <jointvel name="rh_hfe_joint_vel" joint="rh_hfe_joint"/>
    <jointvel name="rh_kfe_joint_vel" joint="rh_kfe_joint"/>
    <actuatorfrc name="lf_haa_joint_torque" actuator="lf_haa_joint"/>
    <actuatorfrc name="lf_hfe_joint_torque" actuator="lf_hfe_joint"/>
    <actuatorfrc name="lf_kfe_joint_torque" actuator="lf_kfe_joint"/>
    <actuatorfrc name="lh_haa_joint_torque" actuator="lh_haa_joint"/>
    <actuatorfrc name="lh_hfe_joint_torque" actuator="lh_hfe_joint"/>
    <actuatorfrc name="lh_kfe_joint_torque" actuator="lh_kfe_joint"/>
    <actuatorfrc name="rf_haa_joint_torque" actuator="rf_haa_joint"/>
    <actuatorfrc name="rf_hfe_joint_torque" actuator="rf_hfe_joint"/>
    <actuatorfrc name="rf_kfe_joint_torque" actuator="rf_kfe_joint"/>
    <actuatorfrc name="rh_haa_joint_torque" actuator="rh_haa_joint"/>
    <actuatorfrc name="rh_hfe_joint_torque" actuator="rh_hfe_joint"/>
    <actuatorfrc name="rh_kfe_joint_torque" actuator="rh_kfe_joint"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <framepos name="base_pos" objtype="site" objname="base"/>
    <framequat name="base_quat" objtype="site" objname="base"/>
    <velocimeter name="base_linvel" site="base"/>
    <gyro name="base_angvel" site="base"/>
    <touch name="lf_touch" site="lf_touch"/>
    <touch name="lh_touch" site="lh_touch"/>
    <touch name="rf_touch" site="rf_touch"/>
    <touch name="rh_touch" site="rh_touch"/>
    <touch name="trunk_touch" site="trunk_touch"/>
  </sensor>
  <keyframe>
    <key name="home" qpos="0 0 0.599259575037 1 0 0 0 -0.2 0.75 -1.5 -0.2 -0.75 1.5 -0.2 0.75 -1.5 -0.2 -0.75 1.5"/>
  </keyframe>
</mujoco>
