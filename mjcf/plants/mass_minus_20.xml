<?xml version="1.0" encoding="utf-8"?>
<!-- Plant variant of hrp2_like.xml, written by scripts/make-plant-variants.py: every link's mass and inertia -20 %. -->
<!--
  hrp2_like.xml: an HRP-2-like humanoid (Kawada/AIST HRP-2 kinematics) for stepstack, MuJoCo 2.2.
  Numbers follow the project's HRP-2-like specification: P = published figure, E = estimate.
  Published (P): kinematic offsets of legs and arms, sole rectangle, joint ranges and torque
  limits, total mass 58 kg, half-sitting posture. Estimated (E): trunk/head/shoulder offsets,
  the mass split over the links, every centre of mass, armatures, collision shapes.
  The spec's mass table sums to 58.8 kg; the published 58 kg total wins, so the pelvis
  (the largest and least certain lump) carries 14.2 kg instead of 15 kg.
  Inertias: every body has an explicit <inertial>, the inertia of a uniform solid box or
  cylinder of roughly the link's size (named in each comment); geoms carry no mass
  (inertiafromgeom=false). All joint frames are parallel to the pelvis frame at q = 0:
  x forward, y left, z up. qpos = root free joint (7), then the 30 hinges in HRP-2's order:
  RLEG_JOINT0..5, LLEG_JOINT0..5, CHEST_JOINT0..1, HEAD_JOINT0..1, RARM_JOINT0..6, LARM_JOINT0..6.
  Robot geoms: contype 1, conaffinity 0 (never collide with each other); floor: contype 1,
  conaffinity 1 (collides with every robot geom).
-->
<mujoco model="hrp2_like">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <!-- 1 ms step, default Euler integrator -->
  <option timestep="0.001" gravity="0 0 -9.81"/>
  <size njmax="500" nconmax="100"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.35 0.45 0.55" width="512" height="512" mark="edge" markrgb="0.6 0.6 0.6"/>
    <material name="grid" texture="grid" texrepeat="20 20" reflectance="0.1"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.6 0.7 0.8" rgb2="0.1 0.1 0.15" width="256" height="256"/>
    <material name="robot" rgba="0.75 0.75 0.8 1"/>
  </asset>
  <default>
    <!-- zero passive damping and friction loss: the controller models no passive force -->
    <joint damping="0" frictionloss="0"/>
    <!-- robot collision geoms: massless, collide with the floor only -->
    <geom contype="1" conaffinity="0" condim="3" mass="0" material="robot"/>
    <motor gear="1" ctrllimited="true"/>
  </default>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 5" dir="-0.3 0.3 -1" diffuse="0.6 0.6 0.6" specular="0.2 0.2 0.2" castshadow="true"/>
    <geom name="floor" type="plane" size="10 10 0.1" material="grid" contype="1" conaffinity="1"/>
    <!-- pelvis origin = the point the hip yaw axes are offset from (P); height set by the keyframe -->
    <body name="pelvis" pos="0 0 0.648702">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="1.8 -2.6 1.2" xyaxes="0.8222 0.5692 0 -0.1778 0.2569 0.9499"/>
      <!-- mass 14.2 kg (E: 15 kg in the spec table, reduced so the total is 58 kg; CoM 0.15 above the origin); CoM (0 0 0.15); inertia of a solid box 0.22x0.26x0.36 m -->
      <inertial pos="0 0 0.15" mass="11.36" diaginertia="0.186682 0.168506 0.109814"/>
      <geom name="pelvis" type="box" pos="0 0 0.1" size="0.11 0.13 0.16"/>
      <site name="pelvis" pos="0 0 0" size="0.02" rgba="1 1 1 1"/>
      <!-- ===== right leg ===== -->
      <!-- hip yaw joint at (0, -0.060, 0) from the pelvis origin (P) -->
      <body name="r_hip_yaw_link" pos="0 -0.06 0">
        <!-- hip yaw, axis z; range and torque P (right side); armature E -->
        <joint name="RLEG_JOINT0" axis="0 0 1" range="-0.7854 0.5236" armature="0.1"/>
        <!-- mass 1.2 kg (E: 1.2 of the 2.0 kg hip links, yaw motor above the hip); CoM (0 0 0.04); inertia of a solid cylinder r=0.05 L=0.1 along z -->
        <inertial pos="0 0 0.04" mass="0.96" diaginertia="0.0014 0.0014 0.0012"/>
        <geom name="r_hip_yaw" type="capsule" fromto="0 0 0.08 0 0 0.01" size="0.05"/>
        <body name="r_hip_roll_link">
          <!-- hip roll, axis x, intersects hip pitch (P); range/torque P; armature E -->
          <joint name="RLEG_JOINT1" axis="1 0 0" range="-0.6109 0.3491" armature="0.2"/>
          <!-- mass 0.8 kg (E: 0.8 of the 2.0 kg hip links); CoM (0 0 0); inertia of a solid box 0.1x0.1x0.1 m -->
          <inertial pos="0 0 0" mass="0.64" diaginertia="0.00106666 0.00106666 0.00106666"/>
          <geom name="r_hip_roll" type="capsule" fromto="-0.05 0 0 0.05 0 0" size="0.055"/>
          <body name="r_thigh">
            <!-- hip pitch, axis y; range/torque P; armature E (large: high gear ratio) -->
            <joint name="RLEG_JOINT2" axis="0 1 0" range="-2.1817 0.733" armature="0.3"/>
            <!-- mass 2.1 kg (E: thigh 2.1 kg; CoM mid-thigh); CoM (0 0 -0.15); inertia of a solid cylinder r=0.06 L=0.3 along z -->
            <inertial pos="0 0 -0.15" mass="1.68" diaginertia="0.014112 0.014112 0.003024"/>
            <geom name="r_thigh" type="capsule" fromto="0 0 -0.03 0 0 -0.27" size="0.06"/>
            <!-- knee 0.300 below the hip (P, thigh length) -->
            <body name="r_shank" pos="0 0 -0.3">
              <!-- knee, axis y; range/torque P; armature E (large) -->
              <joint name="RLEG_JOINT3" axis="0 1 0" range="-0.0349 2.618" armature="0.3"/>
              <!-- mass 1.8 kg (E: shank 1.8 kg; CoM mid-shank); CoM (0 -0.0175 -0.15); inertia of a solid cylinder r=0.05 L=0.3 along z -->
              <inertial pos="0 -0.0175 -0.15" mass="1.44" diaginertia="0.0117 0.0117 0.0018"/>
              <geom name="r_shank" type="capsule" fromto="0 0 -0.02 0 -0.035 -0.26" size="0.05"/>
              <!-- ankle (0, -0.035, -0.300) from the knee (P, shank) -->
              <body name="r_ankle_pitch_link" pos="0 -0.035 -0.3">
                <!-- ankle pitch, axis y; range/torque P; armature E -->
                <joint name="RLEG_JOINT4" axis="0 1 0" range="-1.309 0.733" armature="0.2"/>
                <!-- mass 0.6 kg (E: ankle link 0.6 kg (the cross between ankle pitch and roll)); CoM (0 0 0); inertia of a solid box 0.08x0.08x0.08 m -->
                <inertial pos="0 0 0" mass="0.48" diaginertia="0.000512 0.000512 0.000512"/>
                <geom name="r_ankle_pitch" type="capsule" fromto="0 -0.03 0 0 0.03 0" size="0.035"/>
                <body name="r_ankle_link">
                  <!-- ankle roll, axis x, intersects ankle pitch (P); range/torque P; armature E -->
                  <joint name="RLEG_JOINT5" axis="1 0 0" range="-0.3491 0.6109" armature="0.1"/>
                  <!-- mass 1.3 kg (E: 1.3 of the 1.6 kg foot: roll link and foot frame above the F/T sensor); CoM (0.015 -0.0095 -0.055); inertia of a solid box 0.2x0.12x0.05 m -->
                  <inertial pos="0.015 -0.0095 -0.055" mass="1.04" diaginertia="0.00146466 0.00368334 0.00471466"/>
                  <geom name="r_ankle" type="box" pos="0.015 -0.0095 -0.06" size="0.08 0.05 0.02"/>
                  <!-- welded sole plate below the 6-axis F/T sensor; force/torque sensors measure r_foot against its parent -->
                  <body name="r_foot">
                    <!-- mass 0.3 kg (E: 0.3 of the 1.6 kg foot: sole plate below the sensor); CoM (0.015 -0.0095 -0.095); inertia of a solid box 0.23x0.131x0.02 m -->
                    <inertial pos="0.015 -0.0095 -0.095" mass="0.24" diaginertia="0.00035122 0.001066 0.00140122"/>
                    <!-- sole (P): x in [-0.100, 0.130], y in [-0.075, 0.056] in the sole frame, bottom face 0.105 below the ankle;
                         box 0.230 x 0.131 x 0.020 m; stiff contact so standing sinks well under 1 mm; priority 1 so its parameters win against the floor -->
                    <geom name="r_sole" type="box" pos="0.015 -0.0095 -0.095" size="0.115 0.0655 0.01" priority="1" condim="3" friction="1.0 0.005 0.0001" solref="0.004 1" solimp="0.99 0.999 0.001" rgba="0.25 0.25 0.3 1"/>
                    <site name="r_sole" pos="0 0 -0.105" size="0.01" rgba="0 1 0 1"/>
                    <site name="r_sole_ft" pos="0 0 0" size="0.012" rgba="1 1 0 1"/>
                    <!-- touch zone: slightly larger than the bottom face, 3 mm above and below it -->
                    <site name="r_sole_touch" type="box" pos="0.015 -0.0095 -0.105" size="0.117 0.0675 0.003" rgba="0 0.6 1 0.3"/>
                    <site name="r_sole_corner_fr" pos="0.13 -0.075 -0.105" size="0.006" rgba="1 0 1 1"/>
                    <site name="r_sole_corner_fl" pos="0.13 0.056 -0.105" size="0.006" rgba="1 0 1 1"/>
                    <site name="r_sole_corner_bl" pos="-0.1 0.056 -0.105" size="0.006" rgba="1 0 1 1"/>
                    <site name="r_sole_corner_br" pos="-0.1 -0.075 -0.105" size="0.006" rgba="1 0 1 1"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <!-- ===== left leg ===== -->
      <!-- hip yaw joint at (0, +0.060, 0) from the pelvis origin (P) -->
      <body name="l_hip_yaw_link" pos="0 0.06 0">
        <!-- hip yaw, axis z; range and torque P (left side, yaw mirrored); armature E -->
        <joint name="LLEG_JOINT0" axis="0 0 1" range="-0.5236 0.7854" armature="0.1"/>
        <!-- mass 1.2 kg (E: 1.2 of the 2.0 kg hip links, yaw motor above the hip); CoM (0 0 0.04); inertia of a solid cylinder r=0.05 L=0.1 along z -->
        <inertial pos="0 0 0.04" mass="0.96" diaginertia="0.0014 0.0014 0.0012"/>
        <geom name="l_hip_yaw" type="capsule" fromto="0 0 0.08 0 0 0.01" size="0.05"/>
        <body name="l_hip_roll_link">
          <!-- hip roll, axis x, intersects hip pitch (P); range/torque P, mirrored; armature E -->
          <joint name="LLEG_JOINT1" axis="1 0 0" range="-0.3491 0.6109" armature="0.2"/>
          <!-- mass 0.8 kg (E: 0.8 of the 2.0 kg hip links); CoM (0 0 0); inertia of a solid box 0.1x0.1x0.1 m -->
          <inertial pos="0 0 0" mass="0.64" diaginertia="0.00106666 0.00106666 0.00106666"/>
          <geom name="l_hip_roll" type="capsule" fromto="-0.05 0 0 0.05 0 0" size="0.055"/>
          <body name="l_thigh">
            <!-- hip pitch, axis y; range/torque P; armature E (large: high gear ratio) -->
            <joint name="LLEG_JOINT2" axis="0 1 0" range="-2.1817 0.733" armature="0.3"/>
            <!-- mass 2.1 kg (E: thigh 2.1 kg; CoM mid-thigh); CoM (0 0 -0.15); inertia of a solid cylinder r=0.06 L=0.3 along z -->
            <inertial pos="0 0 -0.15" mass="1.68" diaginertia="0.014112 0.014112 0.003024"/>
            <geom name="l_thigh" type="capsule" fromto="0 0 -0.03 0 0 -0.27" size="0.06"/>
            <!-- knee 0.300 below the hip (P, thigh length) -->
            <body name="l_shank" pos="0 0 -0.3">
              <!-- knee, axis y; range/torque P; armature E (large) -->
              <joint name="LLEG_JOINT3" axis="0 1 0" range="-0.0349 2.618" armature="0.3"/>
              <!-- mass 1.8 kg (E: shank 1.8 kg; CoM mid-shank); CoM (0 0.0175 -0.15); inertia of a solid cylinder r=0.05 L=0.3 along z -->
              <inertial pos="0 0.0175 -0.15" mass="1.44" diaginertia="0.0117 0.0117 0.0018"/>
              <geom name="l_shank" type="capsule" fromto="0 0 -0.02 0 0.035 -0.26" size="0.05"/>
              <!-- ankle (0, +0.035, -0.300) from the knee (P, shank) -->
              <body name="l_ankle_pitch_link" pos="0 0.035 -0.3">
                <!-- ankle pitch, axis y; range/torque P; armature E -->
                <joint name="LLEG_JOINT4" axis="0 1 0" range="-1.309 0.733" armature="0.2"/>
                <!-- mass 0.6 kg (E: ankle link 0.6 kg (the cross between ankle pitch and roll)); CoM (0 0 0); inertia of a solid box 0.08x0.08x0.08 m -->
                <inertial pos="0 0 0" mass="0.48" diaginertia="0.000512 0.000512 0.000512"/>
                <geom name="l_ankle_pitch" type="capsule" fromto="0 -0.03 0 0 0.03 0" size="0.035"/>
                <body name="l_ankle_link">
                  <!-- ankle roll, axis x, intersects ankle pitch (P); range/torque P, mirrored; armature E -->
                  <joint name="LLEG_JOINT5" axis="1 0 0" range="-0.6109 0.3491" armature="0.1"/>
                  <!-- mass 1.3 kg (E: 1.3 of the 1.6 kg foot: roll link and foot frame above the F/T sensor); CoM (0.015 0.0095 -0.055); inertia of a solid box 0.2x0.12x0.05 m -->
                  <inertial pos="0.015 0.0095 -0.055" mass="1.04" diaginertia="0.00146466 0.00368334 0.00471466"/>
                  <geom name="l_ankle" type="box" pos="0.015 0.0095 -0.06" size="0.08 0.05 0.02"/>
                  <!-- welded sole plate below the 6-axis F/T sensor; force/torque sensors measure r_foot against its parent -->
                  <body name="l_foot">
                    <!-- mass 0.3 kg (E: 0.3 of the 1.6 kg foot: sole plate below the sensor); CoM (0.015 0.0095 -0.095); inertia of a solid box 0.23x0.131x0.02 m -->
                    <inertial pos="0.015 0.0095 -0.095" mass="0.24" diaginertia="0.00035122 0.001066 0.00140122"/>
                    <!-- sole (P): x in [-0.100, 0.130], y in [-0.056, 0.075] in the sole frame, bottom face 0.105 below the ankle;
                         box 0.230 x 0.131 x 0.020 m; stiff contact so standing sinks well under 1 mm; priority 1 so its parameters win against the floor -->
                    <geom name="l_sole" type="box" pos="0.015 0.0095 -0.095" size="0.115 0.0655 0.01" priority="1" condim="3" friction="1.0 0.005 0.0001" solref="0.004 1" solimp="0.99 0.999 0.001" rgba="0.25 0.25 0.3 1"/>
                    <site name="l_sole" pos="0 0 -0.105" size="0.01" rgba="0 1 0 1"/>
                    <site name="l_sole_ft" pos="0 0 0" size="0.012" rgba="1 1 0 1"/>
                    <!-- touch zone: slightly larger than the bottom face, 3 mm above and below it -->
                    <site name="l_sole_touch" type="box" pos="0.015 0.0095 -0.105" size="0.117 0.0675 0.003" rgba="0 0.6 1 0.3"/>
                    <site name="l_sole_corner_fr" pos="0.13 -0.056 -0.105" size="0.006" rgba="1 0 1 1"/>
                    <site name="l_sole_corner_fl" pos="0.13 0.075 -0.105" size="0.006" rgba="1 0 1 1"/>
                    <site name="l_sole_corner_bl" pos="-0.1 0.075 -0.105" size="0.006" rgba="1 0 1 1"/>
                    <site name="l_sole_corner_br" pos="-0.1 -0.056 -0.105" size="0.006" rgba="1 0 1 1"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <!-- ===== chest ===== chest yaw about (0.03, 0, 0.35) from the pelvis origin (E) -->
      <body name="chest_link" pos="0.03 0 0.35">
        <!-- chest yaw, axis z; range/torque P; armature E -->
        <joint name="CHEST_JOINT0" axis="0 0 1" range="-0.7854 0.7854" armature="0.2"/>
        <!-- mass 1.5 kg (E: 1.5 of the 14.5 kg chest link + torso); CoM (0 0 0); inertia of a solid cylinder r=0.08 L=0.08 along z -->
        <inertial pos="0 0 0" mass="1.2" diaginertia="0.00256 0.00256 0.00384"/>
        <geom name="chest_link" type="capsule" fromto="0 -0.06 0 0 0.06 0" size="0.06"/>
        <body name="chest">
          <!-- chest pitch, axis y, intersects chest yaw (E); range/torque P; armature E (largest) -->
          <joint name="CHEST_JOINT1" axis="0 1 0" range="-0.0873 1.0472" armature="0.4"/>
          <!-- mass 13 kg (E: torso with batteries, 13.0 of the 14.5 kg; CoM 0.18 above the joint); CoM (-0.02 0 0.18); inertia of a solid box 0.25x0.34x0.34 m -->
          <inertial pos="-0.02 0 0.18" mass="10.4" diaginertia="0.200374 0.154354 0.154354"/>
          <geom name="torso" type="box" pos="-0.02 0 0.14" size="0.13 0.17 0.16"/>
          <!-- head yaw about 0.30 above the chest pitch joint (E) -->
          <body name="head_yaw_link" pos="0 0 0.3">
            <!-- head yaw, axis z; range/torque P; armature E -->
            <joint name="HEAD_JOINT0" axis="0 0 1" range="-0.7854 0.7854" armature="0.05"/>
            <!-- mass 0.5 kg (E: neck, 0.5 of the 1.5 kg head); CoM (0 0 0.02); inertia of a solid cylinder r=0.04 L=0.05 along z -->
            <inertial pos="0 0 0.02" mass="0.4" diaginertia="0.000243334 0.000243334 0.00032"/>
            <geom name="neck" type="capsule" fromto="0 0 0 0 0 0.04" size="0.035"/>
            <body name="head">
              <!-- head pitch, axis y; range/torque P; armature E -->
              <joint name="HEAD_JOINT1" axis="0 1 0" range="-0.5236 0.7854" armature="0.05"/>
              <!-- mass 1 kg (E: head 1.0 of 1.5 kg; top 0.185 above the joint so the straight-legged height is about 1.54 m (P)); CoM (0.01 0 0.09); inertia of a solid box 0.18x0.16x0.19 m -->
              <inertial pos="0.01 0 0.09" mass="0.8" diaginertia="0.00411334 0.00456666 0.00386666"/>
              <geom name="head" type="box" pos="0.01 0 0.09" size="0.09 0.08 0.095"/>
            </body>
          </body>
          <!-- ===== right arm ===== -->
          <!-- shoulder at (0, -0.25, 0.18) from the chest pitch joint (E) -->
          <body name="r_shoulder_pitch_link" pos="0 -0.25 0.18">
            <!-- shoulder pitch, axis y; range/torque P; armature E -->
            <joint name="RARM_JOINT0" axis="0 1 0" range="-3.1416 1.0472" armature="0.2"/>
            <!-- mass 0.6 kg (E: 0.6 of the 1.8 kg shoulder links); CoM (0 0 0); inertia of a solid cylinder r=0.05 L=0.08 along y -->
            <inertial pos="0 0 0" mass="0.48" diaginertia="0.000556 0.0006 0.000556"/>
            <geom name="r_shoulder_pitch" type="capsule" fromto="0 0.03 0 0 -0.03 0" size="0.05"/>
            <body name="r_shoulder_roll_link">
              <!-- shoulder roll, axis x; range/torque P; armature E -->
              <joint name="RARM_JOINT1" axis="1 0 0" range="-1.6581 0.1745" armature="0.2"/>
              <!-- mass 1.2 kg (E: 1.2 of the 1.8 kg shoulder links); CoM (0 0 -0.05); inertia of a solid box 0.1x0.1x0.12 m -->
              <inertial pos="0 0 -0.05" mass="0.96" diaginertia="0.001952 0.001952 0.0016"/>
              <geom name="r_shoulder_roll" type="capsule" fromto="0 0 0 0 0 -0.08" size="0.055"/>
              <body name="r_upper_arm">
                <!-- shoulder yaw, axis z; range/torque P; armature E -->
                <joint name="RARM_JOINT2" axis="0 0 1" range="-1.6057 1.6057" armature="0.1"/>
                <!-- mass 1.6 kg (E: upper arm 1.6 kg; CoM mid-segment); CoM (0 0 -0.14); inertia of a solid cylinder r=0.05 L=0.25 along z -->
                <inertial pos="0 0 -0.14" mass="1.28" diaginertia="0.00746666 0.00746666 0.0016"/>
                <geom name="r_upper_arm" type="capsule" fromto="0 0 -0.06 0 0 -0.22" size="0.05"/>
                <!-- elbow 0.250 below the shoulder (P, upper arm) -->
                <body name="r_forearm" pos="0 0 -0.25">
                  <!-- elbow, axis y; range/torque P; armature E -->
                  <joint name="RARM_JOINT3" axis="0 1 0" range="-2.3911 0.0349" armature="0.1"/>
                  <!-- mass 0.8 kg (E: forearm 0.8 kg; CoM mid-segment); CoM (0 0 -0.12); inertia of a solid cylinder r=0.04 L=0.25 along z -->
                  <inertial pos="0 0 -0.12" mass="0.64" diaginertia="0.00358934 0.00358934 0.000512"/>
                  <geom name="r_forearm" type="capsule" fromto="0 0 0 0 0 -0.21" size="0.045"/>
                  <!-- wrist 0.250 below the elbow (P, forearm) -->
                  <body name="r_wrist_yaw_link" pos="0 0 -0.25">
                    <!-- wrist yaw, axis z; range/torque P; armature E -->
                    <joint name="RARM_JOINT4" axis="0 0 1" range="-1.6057 1.6057" armature="0.03"/>
                    <!-- mass 0.4 kg (E: 0.4 of the 1.1 kg wrist links); CoM (0 0 0); inertia of a solid cylinder r=0.04 L=0.06 along z -->
                    <inertial pos="0 0 0" mass="0.32" diaginertia="0.000224 0.000224 0.000256"/>
                    <geom name="r_wrist_yaw" type="sphere" size="0.04"/>
                    <!-- palm (wrist pitch link); carries the reaching point so the gripper angle does not move it -->
                    <body name="r_hand">
                      <!-- wrist pitch, axis y, intersects wrist yaw (P); range/torque P; armature E -->
                      <joint name="RARM_JOINT5" axis="0 1 0" range="-1.6057 1.6057" armature="0.03"/>
                      <!-- mass 0.7 kg (E: 0.7 of the 1.1 kg wrist links (palm)); CoM (0 0 -0.06); inertia of a solid box 0.08x0.06x0.12 m -->
                      <inertial pos="0 0 -0.06" mass="0.56" diaginertia="0.00084 0.000970664 0.000466666"/>
                      <geom name="r_palm" type="box" pos="0 0 -0.06" size="0.04 0.03 0.06"/>
                      <!-- reaching point 0.17 below the wrist (E) -->
                      <site name="r_hand" pos="0 0 -0.17" size="0.015" rgba="1 0.5 0 1"/>
                      <!-- 1-DoF gripper finger, axis x about 0.10 below the wrist (E) -->
                      <body name="r_gripper" pos="0 0.02 -0.1">
                        <!-- gripper, axis x; range/torque P; armature E -->
                        <joint name="RARM_JOINT6" axis="1 0 0" range="0 0.7854" armature="0.02"/>
                        <!-- mass 0.5 kg (E: hand (gripper finger) 0.5 kg); CoM (0 0 -0.04); inertia of a solid box 0.05x0.02x0.09 m -->
                        <inertial pos="0 0 -0.04" mass="0.4" diaginertia="0.000283334 0.000353334 9.66664e-05"/>
                        <geom name="r_gripper" type="box" pos="0 0 -0.045" size="0.025 0.01 0.045"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
          <!-- ===== left arm ===== -->
          <!-- shoulder at (0, +0.25, 0.18) from the chest pitch joint (E) -->
          <body name="l_shoulder_pitch_link" pos="0 0.25 0.18">
            <!-- shoulder pitch, axis y; range/torque P; armature E -->
            <joint name="LARM_JOINT0" axis="0 1 0" range="-3.1416 1.0472" armature="0.2"/>
            <!-- mass 0.6 kg (E: 0.6 of the 1.8 kg shoulder links); CoM (0 0 0); inertia of a solid cylinder r=0.05 L=0.08 along y -->
            <inertial pos="0 0 0" mass="0.48" diaginertia="0.000556 0.0006 0.000556"/>
            <geom name="l_shoulder_pitch" type="capsule" fromto="0 0.03 0 0 -0.03 0" size="0.05"/>
            <body name="l_shoulder_roll_link">
              <!-- shoulder roll, axis x; range/torque P (left arm as given by the spec); armature E -->
              <joint name="LARM_JOINT1" axis="1 0 0" range="-0.1745 1.6581" armature="0.2"/>
              <!-- mass 1.2 kg (E: 1.2 of the 1.8 kg shoulder links); CoM (0 0 -0.05); inertia of a solid box 0.1x0.1x0.12 m -->
              <inertial pos="0 0 -0.05" mass="0.96" diaginertia="0.001952 0.001952 0.0016"/>
              <geom name="l_shoulder_roll" type="capsule" fromto="0 0 0 0 0 -0.08" size="0.055"/>
              <body name="l_upper_arm">
                <!-- shoulder yaw, axis z; range/torque P; armature E -->
                <joint name="LARM_JOINT2" axis="0 0 1" range="-1.6057 1.6057" armature="0.1"/>
                <!-- mass 1.6 kg (E: upper arm 1.6 kg; CoM mid-segment); CoM (0 0 -0.14); inertia of a solid cylinder r=0.05 L=0.25 along z -->
                <inertial pos="0 0 -0.14" mass="1.28" diaginertia="0.00746666 0.00746666 0.0016"/>
                <geom name="l_upper_arm" type="capsule" fromto="0 0 -0.06 0 0 -0.22" size="0.05"/>
                <!-- elbow 0.250 below the shoulder (P, upper arm) -->
                <body name="l_forearm" pos="0 0 -0.25">
                  <!-- elbow, axis y; range/torque P; armature E -->
                  <joint name="LARM_JOINT3" axis="0 1 0" range="-2.3911 0.0349" armature="0.1"/>
                  <!-- mass 0.8 kg (E: forearm 0.8 kg; CoM mid-segment); CoM (0 0 -0.12); inertia of a solid cylinder r=0.04 L=0.25 along z -->
                  <inertial pos="0 0 -0.12" mass="0.64" diaginertia="0.00358934 0.00358934 0.000512"/>
                  <geom name="l_forearm" type="capsule" fromto="0 0 0 0 0 -0.21" size="0.045"/>
                  <!-- wrist 0.250 below the elbow (P, forearm) -->
                  <body name="l_wrist_yaw_link" pos="0 0 -0.25">
                    <!-- wrist yaw, axis z; range/torque P; armature E -->
                    <joint name="LARM_JOINT4" axis="0 0 1" range="-1.6057 1.6057" armature="0.03"/>
                    <!-- mass 0.4 kg (E: 0.4 of the 1.1 kg wrist links); CoM (0 0 0); inertia of a solid cylinder r=0.04 L=0.06 along z -->
                    <inertial pos="0 0 0" mass="0.32" diaginertia="0.000224 0.000224 0.000256"/>
                    <geom name="l_wrist_yaw" type="sphere" size="0.04"/>
                    <!-- palm (wrist pitch link); carries the reaching point so the gripper angle does not move it -->
                    <body name="l_hand">
                      <!-- wrist pitch, axis y, intersects wrist yaw (P); range/torque P; armature E -->
                      <joint name="LARM_JOINT5" axis="0 1 0" range="-1.6057 1.6057" armature="0.03"/>
                      <!-- mass 0.7 kg (E: 0.7 of the 1.1 kg wrist links (palm)); CoM (0 0 -0.06); inertia of a solid box 0.08x0.06x0.12 m -->
                      <inertial pos="0 0 -0.06" mass="0.56" diaginertia="0.00084 0.000970664 0.000466666"/>
                      <geom name="l_palm" type="box" pos="0 0 -0.06" size="0.04 0.03 0.06"/>
                      <!-- reaching point 0.17 below the wrist (E) -->
                      <site name="l_hand" pos="0 0 -0.17" size="0.015" rgba="1 0.5 0 1"/>
                      <!-- 1-DoF gripper finger, axis x about 0.10 below the wrist (E) -->
                      <body name="l_gripper" pos="0 -0.02 -0.1">
                        <!-- gripper, axis x; range/torque P; armature E -->
                        <joint name="LARM_JOINT6" axis="1 0 0" range="0 0.7854" armature="0.02"/>
                        <!-- mass 0.5 kg (E: hand (gripper finger) 0.5 kg); CoM (0 0 -0.04); inertia of a solid box 0.05x0.02x0.09 m -->
                        <inertial pos="0 0 -0.04" mass="0.4" diaginertia="0.000283334 0.000353334 9.66664e-05"/>
                        <geom name="l_gripper" type="box" pos="0 0 -0.045" size="0.025 0.01 0.045"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <!-- target ball for the reaching task: mocap body, no collision, no mass; by default 0.5 m in front
         of the right hand (half-sitting) at about shoulder height -->
    <body name="target" mocap="true" pos="0.58 -0.36 1.18">
      <geom name="target_ball" type="sphere" size="0.04" rgba="1 0 0 1" contype="0" conaffinity="0" mass="0"/>
    </body>
  </worldbody>

  <!-- one torque motor per hinge, joint order, ctrlrange = the published torque limit (P) -->
  <actuator>
    <motor name="RLEG_JOINT0" joint="RLEG_JOINT0" ctrlrange="-86 86"/>
    <motor name="RLEG_JOINT1" joint="RLEG_JOINT1" ctrlrange="-175 175"/>
    <motor name="RLEG_JOINT2" joint="RLEG_JOINT2" ctrlrange="-151 151"/>
    <motor name="RLEG_JOINT3" joint="RLEG_JOINT3" ctrlrange="-168 168"/>
    <motor name="RLEG_JOINT4" joint="RLEG_JOINT4" ctrlrange="-132 132"/>
    <motor name="RLEG_JOINT5" joint="RLEG_JOINT5" ctrlrange="-73 73"/>
    <motor name="LLEG_JOINT0" joint="LLEG_JOINT0" ctrlrange="-86 86"/>
    <motor name="LLEG_JOINT1" joint="LLEG_JOINT1" ctrlrange="-175 175"/>
    <motor name="LLEG_JOINT2" joint="LLEG_JOINT2" ctrlrange="-151 151"/>
    <motor name="LLEG_JOINT3" joint="LLEG_JOINT3" ctrlrange="-168 168"/>
    <motor name="LLEG_JOINT4" joint="LLEG_JOINT4" ctrlrange="-132 132"/>
    <motor name="LLEG_JOINT5" joint="LLEG_JOINT5" ctrlrange="-73 73"/>
    <motor name="CHEST_JOINT0" joint="CHEST_JOINT0" ctrlrange="-151 151"/>
    <motor name="CHEST_JOINT1" joint="CHEST_JOINT1" ctrlrange="-279 279"/>
    <motor name="HEAD_JOINT0" joint="HEAD_JOINT0" ctrlrange="-9.6 9.6"/>
    <motor name="HEAD_JOINT1" joint="HEAD_JOINT1" ctrlrange="-9.6 9.6"/>
    <motor name="RARM_JOINT0" joint="RARM_JOINT0" ctrlrange="-160 160"/>
    <motor name="RARM_JOINT1" joint="RARM_JOINT1" ctrlrange="-100 100"/>
    <motor name="RARM_JOINT2" joint="RARM_JOINT2" ctrlrange="-49 49"/>
    <motor name="RARM_JOINT3" joint="RARM_JOINT3" ctrlrange="-108 108"/>
    <motor name="RARM_JOINT4" joint="RARM_JOINT4" ctrlrange="-14 14"/>
    <motor name="RARM_JOINT5" joint="RARM_JOINT5" ctrlrange="-19 19"/>
    <motor name="RARM_JOINT6" joint="RARM_JOINT6" ctrlrange="-14 14"/>
    <motor name="LARM_JOINT0" joint="LARM_JOINT0" ctrlrange="-160 160"/>
    <motor name="LARM_JOINT1" joint="LARM_JOINT1" ctrlrange="-100 100"/>
    <motor name="LARM_JOINT2" joint="LARM_JOINT2" ctrlrange="-49 49"/>
    <motor name="LARM_JOINT3" joint="LARM_JOINT3" ctrlrange="-108 108"/>
    <motor name="LARM_JOINT4" joint="LARM_JOINT4" ctrlrange="-14 14"/>
    <motor name="LARM_JOINT5" joint="LARM_JOINT5" ctrlrange="-19 19"/>
    <motor name="LARM_JOINT6" joint="LARM_JOINT6" ctrlrange="-14 14"/>
  </actuator>

  <!-- sole F/T sensors: site *_sole_ft at the ankle (0.105 above the sole frame), axes = foot axes. MuJoCo reports
       the wrench the parent (*_ankle_link) exerts on the welded *_foot body, in the site frame: standing still,
       force z = -(ground normal force - 0.3 kg * g). touch: summed normal force of contacts in *_sole_touch. -->
  <sensor>
    <force name="r_sole_force" site="r_sole_ft"/>
    <torque name="r_sole_torque" site="r_sole_ft"/>
    <touch name="r_sole_touch" site="r_sole_touch"/>
    <force name="l_sole_force" site="l_sole_ft"/>
    <torque name="l_sole_torque" site="l_sole_ft"/>
    <touch name="l_sole_touch" site="l_sole_touch"/>
  </sensor>

  <!-- half-sitting (P); pelvis height from this model's forward kinematics so both sole bottoms are at z = 0 -->
  <keyframe>
    <key name="half_sitting" qpos="0 0 0.648702 1 0 0 0  0 0 -0.453786 0.872665 -0.418879 0  0 0 -0.453786 0.872665 -0.418879 0  0 0  0 0  0.261799 -0.17453 0 -0.523599 0 0 0.1  0.261799 0.17453 0 -0.523599 0 0 0.1" qvel="0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0" ctrl="0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
