<!--
  vicbench scene: floor, the omnidirectional MOCA base (3 velocity-controlled
  DoF), a table whose top is lifted by a driven slide joint, lights and cameras.
  The Panda arm (from example-robot-data's URDF, with the sponge tool) is
  attached at the frame "arm_mount" by vicbench.robot.mujoco_model; the
  sponge-table contact pair and the arm's torque motors are added there too,
  from typed parameters, so that this file holds only geometry.
-->
<mujoco model="vicbench_moca_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" noslip_iterations="3" gravity="0 0 -9.81"/>
  <visual>
    <global offwidth="960" offheight="720"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.82 0.9" rgb2="0.35 0.4 0.5" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.70 0.70 0.68" width="512" height="512"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>
    <material name="base" rgba="0.25 0.27 0.30 1"/>
    <material name="table" rgba="0.72 0.56 0.38 1"/>
    <material name="leg" rgba="0.35 0.35 0.35 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="1 -1 3" dir="-0.3 0.3 -1" directional="true" castshadow="true"/>
    <geom name="floor" type="plane" size="4 4 0.05" material="floor" contype="0" conaffinity="0"/>
    <camera name="overview" pos="1.0 -2.0 1.6" mode="targetbody" target="table_top"/>
    <camera name="side" pos="0.8 -1.9 1.0" xyaxes="1 0 0 0 0.25 0.97"/>

    <!-- MOCA base: SUMMIT-XL STEEL, ~0.84 x 0.52 x 0.42 m, ~90 kg. -->
    <body name="base" pos="0 0 0">
      <joint name="base_x" type="slide" axis="1 0 0"/>
      <joint name="base_y" type="slide" axis="0 1 0"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1"/>
      <geom name="base_chassis" type="box" size="0.42 0.26 0.17" pos="0 0 0.25" material="base" mass="90" contype="0" conaffinity="0"/>
      <geom name="base_tower" type="box" size="0.12 0.12 0.02" pos="0.22 0 0.44" material="leg" mass="0" contype="0" conaffinity="0"/>
      <frame name="arm_mount" pos="0.22 0 0.46"/>
    </body>

    <!-- Table: fixed legs, a top on a driven vertical slide (lift disturbances). -->
    <body name="table_frame" pos="0.85 0 0">
      <geom type="box" size="0.02 0.02 0.34" pos="-0.26 -0.58 0.34" material="leg" contype="0" conaffinity="0"/>
      <geom type="box" size="0.02 0.02 0.34" pos="-0.26 0.58 0.34" material="leg" contype="0" conaffinity="0"/>
      <geom type="box" size="0.02 0.02 0.34" pos="0.26 -0.58 0.34" material="leg" contype="0" conaffinity="0"/>
      <geom type="box" size="0.02 0.02 0.34" pos="0.26 0.58 0.34" material="leg" contype="0" conaffinity="0"/>
      <body name="table_top" pos="0 0 0.70">
        <joint name="table_lift" type="slide" axis="0 0 1" range="-0.05 0.3"/>
        <geom name="table_top" type="box" size="0.30 0.62 0.02" pos="0 0 0" material="table" mass="15" contype="0" conaffinity="0"/>
        <site name="table_surface" pos="0 0 0.02" size="0.01"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="base_x_vel" joint="base_x" kv="30000"/>
    <velocity name="base_y_vel" joint="base_y" kv="30000"/>
    <velocity name="base_yaw_vel" joint="base_yaw" kv="6000"/>
    <position name="table_lift_pos" joint="table_lift" kp="400000" dampratio="1"/>
  </actuator>
</mujoco>
