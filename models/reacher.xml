<!--
  Reacher: a two-link planar arm reaching for a point target.
  Written by this project from the published facts of Gymnasium's Reacher-v4 model
  (see docs/kinematics.md §2); no third-party XML was copied.
  Visual-only assets (textures, materials) are omitted; geom colours are kept.
-->
<mujoco model="reacher">
  <!-- Compiler: angles in radians, masses/inertias derived from geom volume x density. -->
  <compiler angle="radian" inertiafromgeom="true"/>

  <!-- Physics options: 10 ms RK4 steps; every other option is MuJoCo's default. -->
  <option timestep="0.01" integrator="RK4" gravity="0 0 -9.81"/>

  <!-- Defaults: damped, armature-loaded, limited joints; geoms never initiate contacts (contype 0). -->
  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom contype="0" friction="1 0.1 0.1" rgba="0.7 0.7 0 1"/>
  </default>

  <worldbody>
    <!-- Arena: a ground plane and four capsule walls (purely visual; nothing collides). -->
    <geom name="ground" type="plane" pos="0 0 0" size="1 1 10" conaffinity="0" rgba="0.9 0.9 0.9 1"/>
    <geom name="sideS" type="capsule" fromto="-.3 -.3 .01 .3 -.3 .01" size=".02" conaffinity="0" rgba="0.9 0.4 0.6 1"/>
    <geom name="sideE" type="capsule" fromto=".3 -.3 .01 .3 .3 .01" size=".02" conaffinity="0" rgba="0.9 0.4 0.6 1"/>
    <geom name="sideN" type="capsule" fromto="-.3 .3 .01 .3 .3 .01" size=".02" conaffinity="0" rgba="0.9 0.4 0.6 1"/>
    <geom name="sideW" type="capsule" fromto="-.3 -.3 .01 -.3 .3 .01" size=".02" conaffinity="0" rgba="0.9 0.4 0.6 1"/>
    <!-- Decorative post at the shoulder. -->
    <geom name="root" type="cylinder" fromto="0 0 0 0 0 0.02" size=".011" conaffinity="0" rgba="0.9 0.4 0.6 1"/>

    <!-- The arm: link0 (unlimited shoulder joint0), link1 (elbow joint1, +-3 rad), fingertip. -->
    <body name="body0" pos="0 0 .01">
      <joint name="joint0" type="hinge" pos="0 0 0" axis="0 0 1" limited="false"/>
      <geom name="link0" type="capsule" fromto="0 0 0 0.1 0 0" size=".01" rgba="0 0.4 0.6 1"/>
      <body name="body1" pos="0.1 0 0">
        <joint name="joint1" type="hinge" pos="0 0 0" axis="0 0 1" range="-3.0 3.0"/>
        <geom name="link1" type="capsule" fromto="0 0 0 0.1 0 0" size=".01" rgba="0 0.4 0.6 1"/>
        <body name="fingertip" pos="0.11 0 0">
          <geom name="fingertip" type="sphere" pos="0 0 0" size=".01" rgba="0 0.8 0.6 1"/>
        </body>
      </body>
    </body>

    <!-- Target: moved by two slide joints whose ref equals the body offset,
         so qpos[2:4] is the target's world xy. -->
    <body name="target" pos=".1 -.1 .01">
      <joint name="target_x" type="slide" pos="0 0 0" axis="1 0 0" range="-.27 .27" ref=".1"
             armature="0" damping="0" stiffness="0"/>
      <joint name="target_y" type="slide" pos="0 0 0" axis="0 1 0" range="-.27 .27" ref="-.1"
             armature="0" damping="0" stiffness="0"/>
      <geom name="target" type="sphere" pos="0 0 0" size=".009" conaffinity="0" rgba="0.9 0.2 0.2 1"/>
    </body>
  </worldbody>

  <!-- Actuators (order = action index): torque motors, gear 200, ctrl clamped to [-1, 1]. -->
  <actuator>
    <motor name="joint0_motor" joint="joint0" gear="200.0" ctrllimited="true" ctrlrange="-1.0 1.0"/>
    <motor name="joint1_motor" joint="joint1" gear="200.0" ctrllimited="true" ctrlrange="-1.0 1.0"/>
  </actuator>
</mujoco>
