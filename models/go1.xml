<!--
  Go1: a Unitree Go1-class quadruped (12 hinges, 12 torque motors) on a plane.
  Written by this project from published facts (docs/tasks.md §2.1 and the
  numbers of Unitree's go1_description URDF, unitree_ros); no third-party MJCF was copied.
  Collision and rendering use primitives only (rerun draws geoms, there are no meshes).

  Conventions the Rust side depends on:
    * leg order everywhere is FR, FL, RR, RL; per leg hip (abduction, axis x), thigh (axis y),
      calf (knee, axis y); qpos = [root (7), 12 hinges], qvel = [root (6), 12 hinges];
    * actuators are plain torque motors (gear 1) clamped to the URDF effort limits: the PD law
      (legged_gym style, tau = kp (q* - q) - kd qdot, every substep) is computed in Rust, so the
      joints carry no damping here (kd lives in Rust, where domain randomisation scales it);
    * the floor has priority 1 so its friction is the one used in every foot contact
      (domain randomisation writes geom_friction[floor]).

  Inertias: trunk = the URDF trunk link (mass 5.204, COM (0.0223, 0.002, -0.0005), principal
  axes as in tasks.md). Each leg body is the URDF link with the fixed children that MuJoCo's
  URDF import would fuse into it: hip = hip link (0.591) + thigh rotor (0.089), thigh = thigh
  link (0.92) + calf rotor (0.089), calf = calf link (0.135862) + foot (0.06); the combined COM
  and inertia about it were computed with the parallel-axis theorem and are written as
  fullinertia (principal moments: hip 7.341e-4 / 4.684e-4 / 3.987e-4, thigh 4.787e-3 / 4.609e-3 /
  7.093e-4, calf 1.4977e-3 / 1.4847e-3 / 3.584e-5). The URDF's hip rotors (fixed to the trunk) are not counted,
  as in the reference models: total mass 5.204 + 4 (0.68 + 1.009 + 0.195862) = 12.743448 kg.
-->
<mujoco model="go1">
  <compiler angle="radian" autolimits="true"/>

  <!-- Physics: 5 ms steps (legged_gym: dt 0.005, decimation 4; a task may override).
       Euler, not implicitfast: the model has no joint damping and motor actuators have no
       velocity derivative, so implicit integration would have nothing to integrate and only
       cost time; the explicit Rust kd 0.5 is far inside Euler's stability bound
       (kd dt / I ~ 0.5 * 0.005 / 0.01). Newton with a small iteration cap (it stops at
       tolerance, usually in 2-3 iterations); pyramidal cones (cheaper than elliptic). -->
  <option timestep="0.005" integrator="Euler" solver="Newton" iterations="10" ls_iterations="10" cone="pyramidal"/>

  <default>
    <default class="go1">
      <!-- Joint friction and reflected rotor inertia: the Playground Go1 values (armature
           0.005, frictionloss 0.3 hip / 0.3 thigh / 1.0 calf), since the Playground tasks are
           the reference; Menagerie uses armature 0.01 and frictionloss 0.2. Damping 0: kd is in
           Rust. -->
      <joint type="hinge" damping="0" armature="0.005" frictionloss="0.3"/>
      <!-- Robot geoms: contype 1, conaffinity 0, so they touch the floor (contype 0,
           conaffinity 1) but never each other. A terrain geom added later needs conaffinity 1. -->
      <geom contype="1" conaffinity="0" condim="3" rgba="0.25 0.25 0.28 1"/>
      <site group="5" size="0.01" rgba="1 0 0 1"/>
      <default class="abduction">
        <joint axis="1 0 0" range="-0.863 0.863"/>
      </default>
      <default class="thigh">
        <joint axis="0 1 0" range="-0.686 4.501"/>
      </default>
      <default class="calf">
        <joint axis="0 1 0" range="-2.818 -0.888" frictionloss="1.0"/>
      </default>
      <!-- Thigh-motor housing: URDF cylinder r 0.046, length 0.04, axis y, at the thigh joint. -->
      <default class="hip_geom">
        <geom type="cylinder" size="0.046 0.02" quat="0.7071067811865476 0.7071067811865476 0 0" rgba="0.7 0.7 0.7 1"/>
      </default>
      <!-- Thigh and calf links: capsules along the link (r 0.015 / 0.01). The calf capsule stops
           where the foot sphere begins, so a foot touching down never reads as a calf contact. -->
      <default class="thigh_geom">
        <geom type="capsule" size="0.015" fromto="0 0 0 0 0 -0.213"/>
      </default>
      <default class="calf_geom">
        <geom type="capsule" size="0.01" fromto="0 0 0 0 0 -0.19"/>
      </default>
      <!-- Foot: sphere r 0.023 at the calf end. Menagerie's friction 0.8 is written for the
           record, but the floor's priority makes the floor friction (1.0) the one used. -->
      <default class="foot">
        <geom type="sphere" size="0.023" pos="0 0 -0.213" condim="3" friction="0.8 0.02 0.01" rgba="0.1 0.1 0.1 1"/>
      </default>
      <default class="foot_site">
        <site pos="0 0 -0.213"/>
      </default>
    </default>
  </default>

  <!-- Visual only: a grid on the floor. -->
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.1 0.2 0.3" rgb2="0.2 0.3 0.4" width="512" height="512" mark="edge" markrgb="0.8 0.8 0.8"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.2"/>
  </asset>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 3" dir="0 0 -1" diffuse="0.8 0.8 0.8" specular="0.1 0.1 0.1"/>
    <!-- Floor: priority 1 so its friction (1.0, randomised at reset) wins over the robot's. -->
    <geom name="floor" type="plane" size="50 50 0.05" material="grid" contype="0" conaffinity="1" condim="3" priority="1" friction="1 0.005 0.0001"/>

    <!-- Trunk with the free joint; the keyframe "home" places it at z 0.278. -->
    <body name="trunk" childclass="go1" pos="0 0 0.278">
      <inertial pos="0.0223 0.002 -0.0005" quat="-0.00342088 0.705204 0.000106698 0.708996" mass="5.204" diaginertia="0.0716565 0.0630105 0.0168101"/>
      <freejoint name="root"/>
      <!-- Trunk collision (tasks.md 2.1): a box plus two cylinders along x at y = +-0.04 that
           round its sides; and a small box for the head (the URDF camera face is at
           x 0.2785), our addition so a face-plant registers as a trunk contact. -->
      <geom name="trunk_box" type="box" size="0.125 0.04 0.057" rgba="0.85 0.55 0.2 1"/>
      <geom name="trunk_side_R" type="cylinder" size="0.058 0.125" pos="0 -0.04 0" quat="0.7071067811865476 0 0.7071067811865476 0" rgba="0.85 0.55 0.2 1"/>
      <geom name="trunk_side_L" type="cylinder" size="0.058 0.125" pos="0 0.04 0" quat="0.7071067811865476 0 0.7071067811865476 0" rgba="0.85 0.55 0.2 1"/>
      <geom name="trunk_head" type="box" size="0.04 0.045 0.04" pos="0.24 0 0.01" rgba="0.85 0.55 0.2 1"/>
      <!-- IMU: the URDF imu_link position, as Playground's "imu" site (Menagerie puts it at the
           trunk origin). Every IMU sensor reads at this site. -->
      <site name="imu" pos="-0.01592 -0.06659 -0.00617"/>
      <!-- FR (front right). -->
      <body name="FR_hip" pos="0.1881 -0.04675 0">
        <inertial pos="-0.00491659853 0.00762615 -8.865e-05" mass="0.68" fullinertia="0.000399379786 0.000733419392 0.000468422091 1.45901057e-05 1.24609912e-06 -1.57532551e-06"/>
        <joint name="FR_hip_joint" class="abduction"/>
        <geom name="FR_hip_geom" class="hip_geom" pos="0 -0.08 0"/>
        <body name="FR_thigh" pos="0 -0.08 0">
          <inertial pos="-0.00304721506 0.019314995 -0.0305004163" mass="1.009" fullinertia="0.00459879646 0.00468922406 0.000817447857 -6.13739128e-05 -0.000227529117 -0.000610808287"/>
          <joint name="FR_thigh_joint" class="thigh"/>
          <geom name="FR_thigh_geom" class="thigh_geom"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial pos="0.00429862257 0.000976675904 -0.146196894" mass="0.195862" fullinertia="0.00148448395 0.00149763545 3.60682694e-05 -6.18826635e-07 -1.77209168e-05 -3.56626238e-06"/>
            <joint name="FR_calf_joint" class="calf"/>
            <geom name="FR_calf_geom" class="calf_geom"/>
            <geom name="FR_foot" class="foot"/>
            <site name="FR_foot_site" class="foot_site"/>
          </body>
        </body>
      </body>
      <!-- FL (front left). -->
      <body name="FL_hip" pos="0.1881 0.04675 0">
        <inertial pos="-0.00491659853 -0.00762615 -8.865e-05" mass="0.68" fullinertia="0.000399379786 0.000733419392 0.000468422091 -1.45901057e-05 1.24609912e-06 1.57532551e-06"/>
        <joint name="FL_hip_joint" class="abduction"/>
        <geom name="FL_hip_geom" class="hip_geom" pos="0 0.08 0"/>
        <body name="FL_thigh" pos="0 0.08 0">
          <inertial pos="-0.00304721506 -0.019314995 -0.0305004163" mass="1.009" fullinertia="0.00459879646 0.00468922406 0.000817447857 6.13739128e-05 -0.000227529117 0.000610808287"/>
          <joint name="FL_thigh_joint" class="thigh"/>
          <geom name="FL_thigh_geom" class="thigh_geom"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0.00429862257 0.000976675904 -0.146196894" mass="0.195862" fullinertia="0.00148448395 0.00149763545 3.60682694e-05 -6.18826635e-07 -1.77209168e-05 -3.56626238e-06"/>
            <joint name="FL_calf_joint" class="calf"/>
            <geom name="FL_calf_geom" class="calf_geom"/>
            <geom name="FL_foot" class="foot"/>
            <site name="FL_foot_site" class="foot_site"/>
          </body>
        </body>
      </body>
      <!-- RR (rear right). -->
      <body name="RR_hip" pos="-0.1881 -0.04675 0">
        <inertial pos="0.00491659853 0.00762615 -8.865e-05" mass="0.68" fullinertia="0.000399379786 0.000733419392 0.000468422091 -1.45901057e-05 -1.24609912e-06 -1.57532551e-06"/>
        <joint name="RR_hip_joint" class="abduction"/>
        <geom name="RR_hip_geom" class="hip_geom" pos="0 -0.08 0"/>
        <body name="RR_thigh" pos="0 -0.08 0">
          <inertial pos="-0.00304721506 0.019314995 -0.0305004163" mass="1.009" fullinertia="0.00459879646 0.00468922406 0.000817447857 -6.13739128e-05 -0.000227529117 -0.000610808287"/>
          <joint name="RR_thigh_joint" class="thigh"/>
          <geom name="RR_thigh_geom" class="thigh_geom"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0.00429862257 0.000976675904 -0.146196894" mass="0.195862" fullinertia="0.00148448395 0.00149763545 3.60682694e-05 -6.18826635e-07 -1.77209168e-05 -3.56626238e-06"/>
            <joint name="RR_calf_joint" class="calf"/>
            <geom name="RR_calf_geom" class="calf_geom"/>
            <geom name="RR_foot" class="foot"/>
            <site name="RR_foot_site" class="foot_site"/>
          </body>
        </body>
      </body>
      <!-- RL (rear left). -->
      <body name="RL_hip" pos="-0.1881 0.04675 0">
        <inertial pos="0.00491659853 -0.00762615 -8.865e-05" mass="0.68" fullinertia="0.000399379786 0.000733419392 0.000468422091 1.45901057e-05 -1.24609912e-06 1.57532551e-06"/>
        <joint name="RL_hip_joint" class="abduction"/>
        <geom name="RL_hip_geom" class="hip_geom" pos="0 0.08 0"/>
        <body name="RL_thigh" pos="0 0.08 0">
          <inertial pos="-0.00304721506 -0.019314995 -0.0305004163" mass="1.009" fullinertia="0.00459879646 0.00468922406 0.000817447857 6.13739128e-05 -0.000227529117 0.000610808287"/>
          <joint name="RL_thigh_joint" class="thigh"/>
          <geom name="RL_thigh_geom" class="thigh_geom"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0.00429862257 0.000976675904 -0.146196894" mass="0.195862" fullinertia="0.00148448395 0.00149763545 3.60682694e-05 -6.18826635e-07 -1.77209168e-05 -3.56626238e-06"/>
            <joint name="RL_calf_joint" class="calf"/>
            <geom name="RL_calf_geom" class="calf_geom"/>
            <geom name="RL_foot" class="foot"/>
            <site name="RL_foot_site" class="foot_site"/>
          </body>
        </body>
      </body>

    </body>
  </worldbody>

  <!-- Torque motors (order = action index: FR, FL, RR, RL x hip, thigh, calf), gear 1, clamped
       to the URDF effort limits 23.7 / 23.7 / 35.55 N m (the knee has 1.5x the gear ratio). -->
  <actuator>
    <motor name="FR_hip" joint="FR_hip_joint" gear="1" ctrllimited="true" ctrlrange="-23.7 23.7"/>
    <motor name="FR_thigh" joint="FR_thigh_joint" gear="1" ctrllimited="true" ctrlrange="-23.7 23.7"/>
    <motor name="FR_calf" joint="FR_calf_joint" gear="1" ctrllimited="true" ctrlrange="-35.55 35.55"/>
    <motor name="FL_hip" joint="FL_hip_joint" gear="1" ctrllimited="true" ctrlrange="-23.7 23.7"/>
    <motor name="FL_thigh" joint="FL_thigh_joint" gear="1" ctrllimited="true" ctrlrange="-23.7 23.7"/>
    <motor name="FL_calf" joint="FL_calf_joint" gear="1" ctrllimited="true" ctrlrange="-35.55 35.55"/>
    <motor name="RR_hip" joint="RR_hip_joint" gear="1" ctrllimited="true" ctrlrange="-23.7 23.7"/>
    <motor name="RR_thigh" joint="RR_thigh_joint" gear="1" ctrllimited="true" ctrlrange="-23.7 23.7"/>
    <motor name="RR_calf" joint="RR_calf_joint" gear="1" ctrllimited="true" ctrlrange="-35.55 35.55"/>
    <motor name="RL_hip" joint="RL_hip_joint" gear="1" ctrllimited="true" ctrlrange="-23.7 23.7"/>
    <motor name="RL_thigh" joint="RL_thigh_joint" gear="1" ctrllimited="true" ctrlrange="-23.7 23.7"/>
    <motor name="RL_calf" joint="RL_calf_joint" gear="1" ctrllimited="true" ctrlrange="-35.55 35.55"/>
  </actuator>

  <sensor>
    <!-- IMU (Playground names): body-frame angular and linear velocity and acceleration, the
         world z axis of the IMU frame (its z component is the uprightness), world velocities. -->
    <gyro name="gyro" site="imu"/>
    <velocimeter name="local_linvel" site="imu"/>
    <accelerometer name="accelerometer" site="imu"/>
    <framezaxis name="upvector" objtype="site" objname="imu"/>
    <framelinvel name="global_linvel" objtype="site" objname="imu"/>
    <frameangvel name="global_angvel" objtype="site" objname="imu"/>
    <!-- Contact flags vs the floor (data "found" = number of matching contacts, 0 = none):
         each foot; any trunk geom (body1); each thigh and calf capsule (termination and
         penalty terms). -->
    <contact name="FR_foot_contact" geom1="FR_foot" geom2="floor" data="found" reduce="mindist" num="1"/>
    <contact name="FL_foot_contact" geom1="FL_foot" geom2="floor" data="found" reduce="mindist" num="1"/>
    <contact name="RR_foot_contact" geom1="RR_foot" geom2="floor" data="found" reduce="mindist" num="1"/>
    <contact name="RL_foot_contact" geom1="RL_foot" geom2="floor" data="found" reduce="mindist" num="1"/>
    <contact name="trunk_contact" body1="trunk" geom2="floor" data="found" reduce="mindist" num="1"/>
    <contact name="FR_thigh_contact" geom1="FR_thigh_geom" geom2="floor" data="found" reduce="mindist" num="1"/>
    <contact name="FR_calf_contact" geom1="FR_calf_geom" geom2="floor" data="found" reduce="mindist" num="1"/>
    <contact name="FL_thigh_contact" geom1="FL_thigh_geom" geom2="floor" data="found" reduce="mindist" num="1"/>
    <contact name="FL_calf_contact" geom1="FL_calf_geom" geom2="floor" data="found" reduce="mindist" num="1"/>
    <contact name="RR_thigh_contact" geom1="RR_thigh_geom" geom2="floor" data="found" reduce="mindist" num="1"/>
    <contact name="RR_calf_contact" geom1="RR_calf_geom" geom2="floor" data="found" reduce="mindist" num="1"/>
    <contact name="RL_thigh_contact" geom1="RL_thigh_geom" geom2="floor" data="found" reduce="mindist" num="1"/>
    <contact name="RL_calf_contact" geom1="RL_calf_geom" geom2="floor" data="found" reduce="mindist" num="1"/>
  </sensor>

  <!-- Home: standing, upright; abduction outward as legged_gym (a positive rotation about +x
       moves a hanging foot toward +y, so the right legs take -0.1), thigh 0.9, calf -1.8.
       Under explicit PD (kd 0.5) it settles at trunk z 0.237 with kp 35 and 0.192 with kp 20,
       where the rear knees rest on the floor (tasks/tests/go1_model.rs). With Playground's
       inward signs and kp 35 it settles at 0.2594, against 0.2605 measured for Playground's
       own model (tasks.md 2.1), a check that these inertias reproduce its dynamics. -->
  <keyframe>
    <key name="home"
         qpos="0 0 0.278 1 0 0 0
               -0.1 0.9 -1.8  0.1 0.9 -1.8  -0.1 0.9 -1.8  0.1 0.9 -1.8"
         ctrl="0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
