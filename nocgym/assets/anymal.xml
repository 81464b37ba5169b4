<mujoco model="anymal">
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
      <inertial pos="-0.0177939431437 -0.000178169613287 0.00850433901565" mass="26.37317" fullinertia="0.216711743308 1.78516168862 1.83369944958 0.00922381130735 0.0589331887048 -0.000163778017293"/>
      <geom name="trunk" class="/" type="box" contype="2" conaffinity="1" size="0.525 0.16 0.09" friction="1 0.005 0.0001" pos="0 0 0" rgba="0.85 0.35 0.2 1"/>
      <site name="base" class="/" pos="0 0 0" size="0.01"/>
      <site name="trunk_touch" class="/" type="box" pos="0 0 0" size="0.535 0.17 0.1" rgba="0 0 0 0"/>
      <site name="imu" class="/" pos="0.2488 0.00835 0.04628" size="0.015"/>
      <camera name="track" class="/" fovy="45" pos="0.6 -1.9 0.7" xyaxes="0.954 0.301 0 -0.101 0.321 0.942" mode="trackcom"/>
      <body name="LF_HAA_link" pos="0.2999 0.104 0" quat="0.258819045103 0.965925826289 0 0">
        <joint name="LF_HAA" class="/" type="hinge" axis="1 0 0" limited="true" range="-0.72 0.49" damping="0"/>
        <inertial pos="0.056660625674 -0.0152939688033 -0.00829784316525" mass="2.781" fullinertia="0.00329552642971 0.00504434928769 0.00572690385104 -1.03882330587e-05 0.000107062232734 -0.000319491810723"/>
        <body name="LF_HFE_link" pos="0.0599 -0.0725815890911 -0.0419050000001" quat="-0.183012701893 0.683012701894 -0.68301270189 -0.183012701892">
          <joint name="LF_HFE" class="/" type="hinge" axis="1 0 0" limited="true" range="-9.42477796077 9.42477796077" damping="0"/>
          <inertial pos="0.0308147183328 4.64995119156e-05 -0.245695734289" mass="3.071" fullinertia="0.029563793514 0.0299040493329 0.0048610845306 4.42919017759e-05 0.00414242595281 9.44799611879e-05"/>
          <body name="LF_KFE_link" pos="0.1003 4.91132856606e-13 -0.285" quat="1 0 0 0">
            <joint name="LF_KFE" class="/" type="hinge" axis="1 0 0" limited="true" range="-9.42477796077 9.42477796077" damping="0"/>
            <inertial pos="0.00546199925253 -0.0612527694504 -0.0806597811087" mass="0.58842" fullinertia="0.0101611414364 0.00881037982134 0.00154978408097 -5.35713292194e-05 -2.26604268296e-05 -0.00181935369481"/>
            <geom name="LF_KFE_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.0175" friction="1 0.005 0.0001" fromto="0 0 0 0.0118555295939 -0.0798999101721 -0.286594936464" rgba="0.15 0.15 0.18 1"/>
            <geom name="lf_foot" class="/" type="sphere" contype="2" conaffinity="1" size="0.03" friction="1 0.005 0.0001" pos="0.0130500000004 -0.0879499999999 -0.31547" rgba="0.1 0.1 0.1 1"/>
            <site name="lf_foot" class="/" pos="0.0130500000004 -0.0879499999999 -0.33797" quat="0.707106781188 0 0 -0.707106781185" size="0.01"/>
            <site name="lf_touch" class="/" type="sphere" pos="0.0130500000004 -0.0879499999999 -0.31547" size="0.0375" rgba="0 0 0 0"/>
          </body>
          <geom name="LF_HFE_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.045" friction="1 0.005 0.0001" fromto="0 0 0 0.1003 4.91132856606e-13 -0.285" rgba="0.15 0.15 0.18 1"/>
        </body>
        <geom name="LF_HAA_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.05" friction="1 0.005 0.0001" fromto="0 0 0 0.0599 -0.0725815890911 -0.0419050000001" rgba="0.85 0.35 0.2 1"/>
      </body>
      <body name="LH_HAA_link" pos="-0.2999 0.104 0" quat="-2.67648795438e-14 9.98878903155e-14 0.965925826289 -0.258819045103">
        <joint name="LH_HAA" class="/" type="hinge" axis="-1 0 0" limited="true" range="-0.72 0.49" damping="0"/>
        <inertial pos="0.0567633225461 0.0152939688033 -0.00829784316525" mass="2.781" fullinertia="0.00329552642971 0.00504617028808 0.00572872485143 -1.10052613479e-05 -0.000109121102842 0.000319491810723"/>
        <body name="LH_HFE_link" pos="0.0599 0.0725815890911 -0.0419050000001" quat="0.183012701892 0.68301270189 0.683012701894 -0.183012701893">
          <joint name="LH_HFE" class="/" type="hinge" axis="1 0 0" limited="true" range="-9.42477796077 9.42477796077" damping="0"/>
          <inertial pos="0.0308147183328 4.64995119156e-05 -0.245695734289" mass="3.071" fullinertia="0.029563793514 0.0299040493329 0.0048610845306 4.43959017759e-05 0.00414242595281 0.000114793961188"/>
          <body name="LH_KFE_link" pos="0.1003 4.91132856606e-13 -0.285" quat="1 0 0 0">
            <joint name="LH_KFE" class="/" type="hinge" axis="1 0 0" limited="true" range="-9.42477796077 9.42477796077" damping="0"/>
            <inertial pos="0.00546199925193 0.0612527694504 -0.0806597811087" mass="0.58842" fullinertia="0.0101611414364 0.00881037982134 0.00154978408097 5.35713292326e-05 -2.26604268474e-05 0.00181935369481"/>
            <geom name="LH_KFE_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.0175" friction="1 0.005 0.0001" fromto="0 0 0 0.0118555295931 0.0798999101722 -0.286594936464" rgba="0.15 0.15 0.18 1"/>
            <geom name="lh_foot" class="/" type="sphere" contype="2" conaffinity="1" size="0.03" friction="1 0.005 0.0001" pos="0.0130499999996 0.0879500000001 -0.31547" rgba="0.1 0.1 0.1 1"/>
            <site name="lh_foot" class="/" pos="0.0130499999996 0.0879500000001 -0.33797" quat="0.707106781188 0 0 -0.707106781185" size="0.01"/>
            <site name="lh_touch" class="/" type="sphere" pos="0.0130499999996 0.0879500000001 -0.31547" size="0.0375" rgba="0 0 0 0"/>
          </body>
          <geom name="LH_HFE_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.045" friction="1 0.005 0.0001" fromto="0 0 0 0.1003 4.91132856606e-13 -0.285" rgba="0.15 0.15 0.18 1"/>
        </body>
        <geom name="LH_HAA_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.05" friction="1 0.005 0.0001" fromto="0 0 0 0.0599 0.0725815890911 -0.0419050000001" rgba="0.85 0.35 0.2 1"/>
      </body>
      <body name="RF_HAA_link" pos="0.2999 -0.104 0" quat="-0.258819045103 0.965925826289 0 0">
        <joint name="RF_HAA" class="/" type="hinge" axis="1 0 0" limited="true" range="-0.49 0.72" damping="0"/>
        <inertial pos="0.0567633225456 0.0152939688033 -0.00829784316525" mass="2.781" fullinertia="0.00329552642971 0.00504617028808 0.00572872485143 -1.1005261352e-05 -0.000109121102842 0.000319491810724"/>
        <body name="RF_HFE_link" pos="0.0599 0.0725815890911 -0.0419050000001" quat="0.183012701893 0.683012701894 0.68301270189 -0.183012701892">
          <joint name="RF_HFE" class="/" type="hinge" axis="-1 0 0" limited="true" range="-9.42477796077 9.42477796077" damping="0"/>
          <inertial pos="0.0308147183328 4.64995112039e-05 -0.245695734289" mass="3.071" fullinertia="0.029563793514 0.0299040493329 0.0048610845306 4.439590178e-05 0.00414242595281 0.000114793961099"/>
          <body name="RF_KFE_link" pos="0.1003 -4.91132856606e-13 -0.285" quat="1 0 0 0">
            <joint name="RF_KFE" class="/" type="hinge" axis="-1 0 0" limited="true" range="-9.42477796077 9.42477796077" damping="0"/>
            <inertial pos="0.00546199925253 0.0612527694504 -0.0806597811087" mass="0.58842" fullinertia="0.0101611414364 0.00881037982134 0.00154978408097 5.35713292194e-05 -2.26604268296e-05 0.00181935369481"/>
            <geom name="RF_KFE_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.0175" friction="1 0.005 0.0001" fromto="0 0 0 0.0118555295939 0.0798999101721 -0.286594936464" rgba="0.15 0.15 0.18 1"/>
            <geom name="rf_foot" class="/" type="sphere" contype="2" conaffinity="1" size="0.03" friction="1 0.005 0.0001" pos="0.0130500000004 0.0879499999999 -0.31547" rgba="0.1 0.1 0.1 1"/>
            <site name="rf_foot" class="/" pos="0.0130500000004 0.0879499999999 -0.33797" quat="0.707106781188 0 0 0.707106781185" size="0.01"/>
            <site name="rf_touch" class="/" type="sphere" pos="0.0130500000004 0.0879499999999 -0.31547" size="0.0375" rgba="0 0 0 0"/>
          </body>
          <geom name="RF_HFE_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.045" friction="1 0.005 0.0001" fromto="0 0 0 0.1003 -4.91132856606e-13 -0.285" rgba="0.15 0.15 0.18 1"/>
        </body>
        <geom name="RF_HAA_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.05" friction="1 0.005 0.0001" fromto="0 0 0 0.0599 0.0725815890911 -0.0419050000001" rgba="0.85 0.35 0.2 1"/>
      </body>
      <body name="RH_HAA_link" pos="-0.2999 -0.104 0" quat="2.67648795438e-14 9.98878903155e-14 0.965925826289 0.258819045103">
        <joint name="RH_HAA" class="/" type="hinge" axis="-1 0 0" limited="true" range="-0.49 0.72" damping="0"/>
        <inertial pos="0.0566606256744 -0.0152939688033 -0.00829784316525" mass="2.781" fullinertia="0.00329552642971 0.0050443492877 0.00572690385105 -1.0388233062e-05 0.000107062232734 -0.000319491810724"/>
        <body name="RH_HFE_link" pos="0.0599 -0.0725815890911 -0.0419050000001" quat="0.183012701892 -0.68301270189 0.683012701894 0.183012701893">
          <joint name="RH_HFE" class="/" type="hinge" axis="-1 0 0" limited="true" range="-9.42477796077 9.42477796077" damping="0"/>
          <inertial pos="0.0308147183328 4.64995112039e-05 -0.245695734289" mass="3.071" fullinertia="0.029563793514 0.0299040493329 0.0048610845306 4.429190178e-05 0.00414242595281 9.44799610993e-05"/>
          <body name="RH_KFE_link" pos="0.1003 -4.91132856606e-13 -0.285" quat="1 0 0 0">
            <joint name="RH_KFE" class="/" type="hinge" axis="-1 0 0" limited="true" range="-9.42477796077 9.42477796077" damping="0"/>
            <inertial pos="0.00546199925193 -0.0612527694504 -0.0806597811087" mass="0.58842" fullinertia="0.0101611414364 0.00881037982134 0.00154978408097 -5.35713292326e-05 -2.26604268474e-05 -0.00181935369481"/>
            <geom name="RH_KFE_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.0175" friction="1 0.005 0.0001" fromto="0 0 0 0.0118555295931 -0.0798999101722 -0.286594936464" rgba="0.15 0.15 0.18 1"/>
            <geom name="rh_foot" class="/" type="sphere" contype="2" conaffinity="1" size="0.03" friction="1 0.005 0.0001" pos="0.0130499999996 -0.0879500000001 -0.31547" rgba="0.1 0.1 0.1 1"/>
            <site name="rh_foot" class="/" pos="0.0130499999996 -0.0879500000001 -0.33797" quat="0.707106781188 0 0 0.707106781185" size="0.01"/>
            <site name="rh_touch" class="/" type="sphere" pos="0.0130499999996 -0.0879500000001 -0.31547" size="0.0375" rgba="0 0 0 0"/>
          </body>
          <geom name="RH_HFE_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.045" friction="1 0.005 0.0001" fromto="0 0 0 0.1003 -4.91132856606e-13 -0.285" rgba="0.15 0.15 0.18 1"/>
        </body>
        <geom name="RH_HAA_segment" class="/" type="capsule" contype="2" conaffinity="1" size="0.05" friction="1 0.005 0.0001" fromto="0 0 0 0.0599 -0.0725815890911 -0.0419050000001" rgba="0.85 0.35 0.2 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="LF_HAA" class="/" gear="1" joint="LF_HAA"/>
    <motor name="LF_HFE" class="/" gear="1" joint="LF_HFE"/>
    <motor name="LF_KFE" class="/" gear="1" joint="LF_KFE"/>
    <motor name="LH_HAA" class="/" gear="1" joint="LH_HAA"/>
    <motor name="LH_HFE" class="/" gear="1" joint="LH_HFE"/>
    <motor name="LH_KFE" class="/" gear="1" joint="LH_KFE"/>
    <motor name="RF_HAA" class="/" gear="1" joint="RF_HAA"/>
    <motor name="RF_HFE" class="/" gear="1" joint="RF_HFE"/>
    <motor name="RF_KFE" class="/" gear="1" joint="RF_KFE"/>
    <motor name="RH_HAA" class="/" gear="1" joint="RH_HAA"/>
    <motor name="RH_HFE" class="/" gear="1" joint="RH_HFE"/>
    <motor name="RH_KFE" class="/" gear="1" joint="RH_KFE"/>
  </actuator>
  <sensor>
    <jointpos name="LF_HAA_pos" joint="LF_HAA"/>
    <jointpos name="LF_HFE_pos" joint="LF_HFE"/>
    <jointpos name="LF_KFE_pos" joint="LF_KFE"/>
    <jointpos name="LH_HAA_pos" joint="LH_HAA"/>
    <jointpos name="LH_HFE_pos" joint="LH_HFE"/>
    <jointpos name="LH_KFE_pos" joint="LH_KFE"/>
    <jointpos name="RF_HAA_pos" joint="RF_HAA"/>
    <jointpos name="RF_HFE_pos" joint="RF_HFE"/>
    <jointpos name="RF_KFE_pos" joint="RF_KFE"/>
    <jointpos name="RH_HAA_pos" joint="RH_HAA"/>
    <jointpos name="RH_HFE_pos" joint="RH_HFE"/>
    <jointpos name="RH_KFE_pos" joint="RH_KFE"/>
    <jointvel name="LF_HAA_vel" joint="LF_HAA"/>
    <jointvel name="LF_HFE_vel" joint="LF_HFE"/>
    <jointvel name="LF_KFE_vel" joint="LF_KFE"/>
    <jointvel name="LH_HAA_vel" joint="LH_HAA"/>
    <jointvel name="LH_HFE_vel" joint="LH_HFE"/>
    <jointvel name="LH_KFE_vel" joint="LH_KFE"/>
    <jointvel name="RF_HAA_vel" joint="RF_HAA"/>
    <jointvel name="RF_HFE_vel" joint="RF_HFE"/>
    <jointvel name="RF_KFE_vel" joint="RF_KFE"/>
    <jointvel name="RH_HAA_vel" joint="RH_HAA"/>
    <jointvel name="RH_HFE_vel" joint="RH_HFE"/>
    <jointvel name="RH_KFE_vel" joint="RH_KFE"/>
    <actuatorfrc name="LF_HAA_torque" actuator="LF_HAA"/>
    <actuatorfrc name="LF_HFE_torque" actuator="LF_HFE"/>
    <actuatorfrc name="LF_KFE_torque" actuator="LF_KFE"/>
    <actuatorfrc name="LH_HAA_torque" actuator="LH_HAA"/>
    <actuatorfrc name="LH_HFE_torque" actuator="LH_HFE"/>
    <actuatorfrc name="LH_KFE_torque" actuator="LH_KFE"/>
    <actuatorfrc name="RF_HAA_torque" actuator="RF_HAA"/>
    <actuatorfrc name="RF_HFE_torque" actuator="RF_HFE"/>
    <actuatorfrc name="RF_KFE_torque" actuator="RF_KFE"/>
    <actuatorfrc name="RH_HAA_torque" actuator="RH_HAA"/>
    <actuatorfrc name="RH_HFE_torque" actuator="RH_HFE"/>
    <actuatorfrc name="RH_KFE_torque" actuator="RH_KFE"/>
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
    <key name="home" qpos="0 0 0.521538418822 1 0 0 0 0 0.6 -1 0 -0.6 1 0 0.6 -1 0 -0.6 1"/>
  </keyframe>
</mujoco>
