<!--
  Shadow Dexterous Hand (OpenAI / gymnasium-robotics layout) holding a 5 cm cube, written for this
  workbench from the fact tables in docs/kinematics.md §3 and the re-creation spec in
  docs/tasks.md §3.2. No upstream file is copied; names follow GR's so the task and the fact tables agree.

  What differs from GR's manipulate_block.xml, and why:
  * mesh-free: the 23 visual meshes are gone; the collision geoms are the only geometry, so they
    carry a visible rgba and sit in group 1 (GR: group 4, hidden by default) for the viewer.
  * the forearm's convex-hull collision mesh is the axis-aligned box of its bounding size (§3.9);
    the cube never reaches the forearm, and the body's explicit inertial makes the geom massless.
  * the goal marker `target` is a mocap body (GR: a free joint that free-falls), so nq 31, nv 30.
  * no floor: nothing but a dropped cube would touch it, and a dropped cube ends the episode.
  * timestep 1/480 s, so that 8 substeps give 60 Hz control (GR: 0.002 s × 20).
  * the 32 single-joint tendons (T_WRJ1r … T_THJ0l) are omitted: each limit is looser than its
    joint's own range (§3.6), so they never act. All 12 two-joint finger tendons are kept; only
    the four *J1c ones ever act (they couple J0 to J1).
  * the 24 jointpos sensors are omitted (the task reads qpos); fingertip force/torque sensors are
    added first (IsaacGym's fingertip force sensors), the 5 touch sensors follow.
  * object_hidden (GR's 0/0 visual inner cube of half 0.024, mass 0) is omitted: visual only.
  Gravity stays on for the whole model, as in GR's MuJoCo hand: IsaacGym switches it off for the
  hand links only, but here those are welded (forearm) or held by position servos.
-->
<mujoco model="shadow_hand_block">
  <compiler angle="radian" autolimits="true"/>
  <!-- §3.1: Euler, pyramidal, Newton, ls_iterations 50 and tolerance 1e-8 are MuJoCo's defaults,
       written out so they cannot drift. -->
  <option timestep="0.0020833333333333333" iterations="20" ls_iterations="50" tolerance="1e-8"
          integrator="Euler" cone="pyramidal" solver="Newton" gravity="0 0 -9.81"/>

  <default>
    <!-- childclass of the forearm: every hand joint, site and actuator. -->
    <default class="robot0:asset_class">
      <joint limited="true" damping="0.1" armature="0.001" margin="0.01" frictionloss="0.001"/>
      <!-- reaches only V_thbase / V_thhub, the hand geoms with no class of their own. -->
      <geom friction="1 0.005 0.001" condim="3" margin="0.0005" contype="1" conaffinity="1"/>
      <site size="0.005" rgba="0.4 0.9 0.4 1"/>
      <general ctrllimited="true" forcelimited="true"/>
    </default>
    <!-- Collision geoms: a sibling of asset_class, so it takes MuJoCo's geom defaults (friction
         1 0.005 0.0001, margin 0), not asset_class's. contype 1 / conaffinity 0: hand geoms do not
         collide with each other except through the explicit pairs below. -->
    <default class="robot0:DC_Hand">
      <geom contype="1" conaffinity="0" group="1" rgba="0.75 0.62 0.52 1"/>
    </default>
    <default class="robot0:D_Touch">
      <site type="box" size="0.009 0.004 0.013" pos="0 -0.004 0.018" rgba="0.8 0.8 0.8 0.15" group="4"/>
    </default>
  </default>

  <worldbody>
    <light name="light0" directional="true" pos="0 1 4" dir="0 0 -1" ambient="0.2 0.2 0.2"
           diffuse="0.8 0.8 0.8" specular="0.3 0.3 0.3" castshadow="false"/>

    <!-- GR's world frame: fingers along world −y, palm normal up (+z). -->
    <body name="robot0:hand mount" pos="1 1.25 0.15" euler="1.5708 0 3.14159">
      <inertial pos="0 0 0" mass="0.1" diaginertia="0.001 0.001 0.001"/>
      <body name="robot0:forearm" childclass="robot0:asset_class" pos="0 0.01 0">
        <inertial pos="0.001 -0.002 0.29" quat="0.982 -0.016 0 -0.188" mass="4" diaginertia="0.01 0.01 0.0075"/>
        <!-- §3.9's box in place of forearm_electric_cvx.stl (same bounding box, forearm frame). -->
        <geom name="robot0:C_forearm" class="robot0:DC_Hand" type="box" pos="6.5927e-05 0.0099422 0.15409"
              size="0.067585 0.06758 0.11405" rgba="0.4 0.5 0.6 0.7"/>
        <body name="robot0:wrist" pos="0 0 0.256">
          <inertial pos="0.003 0 0.016" quat="0.504 0.496 0.495 0.504" mass="0.3" diaginertia="0.001 0.001 0.001"/>
          <joint name="robot0:WRJ1" type="hinge" axis="0 1 0" range="-0.489 0.14" damping="0.5" armature="0.005"/>
          <geom name="robot0:C_wrist" class="robot0:DC_Hand" type="capsule" size="0.015 0.01" quat="0.707 0.707 0 0"/>
          <body name="robot0:palm" pos="0 0 0.034">
            <inertial pos="0.006 0 0.036" quat="0.716 0.044 0.075 0.693" mass="0.3" diaginertia="0.001 0.001 0.001"/>
            <joint name="robot0:WRJ0" type="hinge" axis="1 0 0" range="-0.698 0.489" damping="0.5" armature="0.005"/>
            <geom name="robot0:C_palm0" class="robot0:DC_Hand" type="box" pos="0.011 0 0.038" size="0.032 0.0111 0.049"/>
            <geom name="robot0:C_palm1" class="robot0:DC_Hand" type="box" pos="-0.032 0 0.014" size="0.011 0.0111 0.025"/>

            <!-- First finger. Distal capsules use condim 4 (torsional friction on the cube). -->
            <body name="robot0:ffknuckle" pos="0.033 0 0.095">
              <inertial pos="0 0 0" quat="0.52 0.854 0.006 -0.003" mass="0.008" diaginertia="1e-05 1e-05 1e-05"/>
              <joint name="robot0:FFJ3" type="hinge" axis="0 1 0" range="-0.349 0.349"/>
              <body name="robot0:ffproximal">
                <inertial pos="0 0 0.023" quat="0.707 -0.004 0.004 0.707" mass="0.014" diaginertia="1e-05 1e-05 1e-05"/>
                <joint name="robot0:FFJ2" type="hinge" axis="1 0 0" range="0 1.571"/>
                <geom name="robot0:C_ffproximal" class="robot0:DC_Hand" type="capsule" pos="0 0 0.0225" size="0.01 0.0225"/>
                <body name="robot0:ffmiddle" pos="0 0 0.045">
                  <inertial pos="0 0 0.011" quat="0.707 0 0 0.707" mass="0.012" diaginertia="1e-05 1e-05 1e-05"/>
                  <joint name="robot0:FFJ1" type="hinge" axis="1 0 0" range="0 1.571"/>
                  <geom name="robot0:C_ffmiddle" class="robot0:DC_Hand" type="capsule" pos="0 0 0.0125" size="0.00805 0.0125"/>
                  <body name="robot0:ffdistal" pos="0 0 0.025">
                    <inertial pos="0 0 0.015" quat="0.707 -0.003 0.003 0.707" mass="0.01" diaginertia="1e-05 1e-05 1e-05"/>
                    <joint name="robot0:FFJ0" type="hinge" axis="1 0 0" range="0 1.571"/>
                    <geom name="robot0:C_ffdistal" class="robot0:DC_Hand" type="capsule" pos="0 0 0.012" size="0.00705 0.012" condim="4"/>
                    <site name="robot0:S_fftip" pos="0 0 0.026" group="3"/>
                    <site name="robot0:Tch_fftip" class="robot0:D_Touch"/>
                  </body>
                </body>
              </body>
            </body>

            <!-- Middle finger. -->
            <body name="robot0:mfknuckle" pos="0.011 0 0.099">
              <inertial pos="0 0 0" quat="0.52 0.854 0.006 -0.003" mass="0.008" diaginertia="1e-05 1e-05 1e-05"/>
              <joint name="robot0:MFJ3" type="hinge" axis="0 1 0" range="-0.349 0.349"/>
              <body name="robot0:mfproximal">
                <inertial pos="0 0 0.023" quat="0.707 -0.004 0.004 0.707" mass="0.014" diaginertia="1e-05 1e-05 1e-05"/>
                <joint name="robot0:MFJ2" type="hinge" axis="1 0 0" range="0 1.571"/>
                <geom name="robot0:C_mfproximal" class="robot0:DC_Hand" type="capsule" pos="0 0 0.0225" size="0.01 0.0225"/>
                <body name="robot0:mfmiddle" pos="0 0 0.045">
                  <inertial pos="0 0 0.012" quat="0.707 0 0 0.707" mass="0.012" diaginertia="1e-05 1e-05 1e-05"/>
                  <joint name="robot0:MFJ1" type="hinge" axis="1 0 0" range="0 1.571"/>
                  <geom name="robot0:C_mfmiddle" class="robot0:DC_Hand" type="capsule" pos="0 0 0.0125" size="0.00805 0.0125"/>
                  <body name="robot0:mfdistal" pos="0 0 0.025">
                    <inertial pos="0 0 0.015" quat="0.707 -0.003 0.003 0.707" mass="0.01" diaginertia="1e-05 1e-05 1e-05"/>
                    <joint name="robot0:MFJ0" type="hinge" axis="1 0 0" range="0 1.571"/>
                    <geom name="robot0:C_mfdistal" class="robot0:DC_Hand" type="capsule" pos="0 0 0.012" size="0.00705 0.012" condim="4"/>
                    <site name="robot0:S_mftip" pos="0 0 0.026" group="3"/>
                    <site name="robot0:Tch_mftip" class="robot0:D_Touch"/>
                  </body>
                </body>
              </body>
            </body>

            <!-- Ring finger. -->
            <body name="robot0:rfknuckle" pos="-0.011 0 0.095">
              <inertial pos="0 0 0" quat="0.52 0.854 0.006 -0.003" mass="0.008" diaginertia="1e-05 1e-05 1e-05"/>
              <joint name="robot0:RFJ3" type="hinge" axis="0 1 0" range="-0.349 0.349"/>
              <body name="robot0:rfproximal">
                <inertial pos="0 0 0.023" quat="0.707 -0.004 0.004 0.707" mass="0.014" diaginertia="1e-05 1e-05 1e-05"/>
                <joint name="robot0:RFJ2" type="hinge" axis="1 0 0" range="0 1.571"/>
                <geom name="robot0:C_rfproximal" class="robot0:DC_Hand" type="capsule" pos="0 0 0.0225" size="0.01 0.0225"/>
                <body name="robot0:rfmiddle" pos="0 0 0.045">
                  <inertial pos="0 0 0.012" quat="0.707 0 0 0.707" mass="0.012" diaginertia="1e-05 1e-05 1e-05"/>
                  <joint name="robot0:RFJ1" type="hinge" axis="1 0 0" range="0 1.571"/>
                  <geom name="robot0:C_rfmiddle" class="robot0:DC_Hand" type="capsule" pos="0 0 0.0125" size="0.00805 0.0125"/>
                  <body name="robot0:rfdistal" pos="0 0 0.025">
                    <inertial pos="0 0 0.015" quat="0.707 -0.003 0.003 0.707" mass="0.01" diaginertia="1e-05 1e-05 1e-05"/>
                    <joint name="robot0:RFJ0" type="hinge" axis="1 0 0" range="0 1.571"/>
                    <geom name="robot0:C_rfdistal" class="robot0:DC_Hand" type="capsule" pos="0 0 0.012" size="0.00705 0.012" condim="4"/>
                    <site name="robot0:S_rftip" pos="0 0 0.026" group="3"/>
                    <site name="robot0:Tch_rftip" class="robot0:D_Touch"/>
                  </body>
                </body>
              </body>
            </body>

            <!-- Little finger, on its metacarpal (LFJ4 axis is GR's (0.571, 0, 0.821), normalised by MuJoCo). -->
            <body name="robot0:lfmetacarpal" pos="-0.017 0 0.044">
              <inertial pos="-0.014 0.001 0.014" quat="0.709 -0.092 -0.063 0.696" mass="0.075" diaginertia="1e-05 1e-05 1e-05"/>
              <joint name="robot0:LFJ4" type="hinge" axis="0.571 0 0.821" range="0 0.785"/>
              <geom name="robot0:C_lfmetacarpal" class="robot0:DC_Hand" type="box" pos="-0.0165 0 0.01" size="0.0095 0.0111 0.025"/>
              <body name="robot0:lfknuckle" pos="-0.017 0 0.044">
                <inertial pos="0 0 0" quat="0.52 0.854 0.006 -0.003" mass="0.008" diaginertia="1e-05 1e-05 1e-05"/>
                <joint name="robot0:LFJ3" type="hinge" axis="0 1 0" range="-0.349 0.349"/>
                <body name="robot0:lfproximal">
                  <inertial pos="0 0 0.023" quat="0.707 -0.004 0.004 0.707" mass="0.014" diaginertia="1e-05 1e-05 1e-05"/>
                  <joint name="robot0:LFJ2" type="hinge" axis="1 0 0" range="0 1.571"/>
                  <geom name="robot0:C_lfproximal" class="robot0:DC_Hand" type="capsule" pos="0 0 0.0225" size="0.01 0.0225"/>
                  <body name="robot0:lfmiddle" pos="0 0 0.045">
                    <inertial pos="0 0 0.012" quat="0.707 0 0 0.707" mass="0.012" diaginertia="1e-05 1e-05 1e-05"/>
                    <joint name="robot0:LFJ1" type="hinge" axis="1 0 0" range="0 1.571"/>
                    <geom name="robot0:C_lfmiddle" class="robot0:DC_Hand" type="capsule" pos="0 0 0.0125" size="0.00805 0.0125"/>
                    <body name="robot0:lfdistal" pos="0 0 0.025">
                      <inertial pos="0 0 0.015" quat="0.707 -0.003 0.003 0.707" mass="0.01" diaginertia="1e-05 1e-05 1e-05"/>
                      <joint name="robot0:LFJ0" type="hinge" axis="1 0 0" range="0 1.571"/>
                      <geom name="robot0:C_lfdistal" class="robot0:DC_Hand" type="capsule" pos="0 0 0.012" size="0.00705 0.012" condim="4"/>
                      <site name="robot0:S_lftip" pos="0 0 0.026" group="3"/>
                      <site name="robot0:Tch_lftip" class="robot0:D_Touch"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>

            <!-- Thumb. V_thbase / V_thhub are GR's 1 mm boxes at the joint centres (asset_class geom
                 defaults, conaffinity 1); kept because they are not meshes. -->
            <body name="robot0:thbase" pos="0.034 -0.009 0.029" axisangle="0 1 0 0.785">
              <inertial pos="0 0 0" mass="0.01" diaginertia="1e-05 1e-05 1e-05"/>
              <joint name="robot0:THJ4" type="hinge" axis="0 0 -1" range="-1.047 1.047"/>
              <geom name="robot0:V_thbase" type="box" size="0.001 0.001 0.001" group="1"/>
              <body name="robot0:thproximal">
                <inertial pos="0 0 0.017" quat="0.982 0 0.001 0.191" mass="0.016" diaginertia="1e-05 1e-05 1e-05"/>
                <joint name="robot0:THJ3" type="hinge" axis="1 0 0" range="0 1.222"/>
                <geom name="robot0:C_thproximal" class="robot0:DC_Hand" type="capsule" pos="0 0 0.019" size="0.013 0.019"/>
                <body name="robot0:thhub" pos="0 0 0.038">
                  <inertial pos="0 0 0" mass="0.002" diaginertia="1e-05 1e-05 1e-05"/>
                  <joint name="robot0:THJ2" type="hinge" axis="1 0 0" range="-0.209 0.209"/>
                  <geom name="robot0:V_thhub" type="box" size="0.001 0.001 0.001" group="1"/>
                  <body name="robot0:thmiddle">
                    <inertial pos="0 0 0.016" quat="1 -0.001 -0.007 0.003" mass="0.016" diaginertia="1e-05 1e-05 1e-05"/>
                    <joint name="robot0:THJ1" type="hinge" axis="0 1 0" range="-0.524 0.524"/>
                    <geom name="robot0:C_thmiddle" class="robot0:DC_Hand" type="capsule" pos="0 0 0.016" size="0.011 0.016"/>
                    <body name="robot0:thdistal" pos="0 0 0.032">
                      <inertial pos="0 0 0.016" quat="0.999 -0.005 -0.047 0.005" mass="0.016" diaginertia="1e-05 1e-05 1e-05"/>
                      <joint name="robot0:THJ0" type="hinge" axis="0 1 0" range="-1.571 0"/>
                      <geom name="robot0:C_thdistal" class="robot0:DC_Hand" type="capsule" pos="0 0 0.013" size="0.00918 0.013" condim="4"/>
                      <site name="robot0:S_thtip" pos="0 0 0.0275" group="3"/>
                      <site name="robot0:Tch_thtip" class="robot0:D_Touch" size="0.005 0.011 0.016" pos="-0.005 0 0.02"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <!-- The cube, after the hand so its free joint follows the 24 hinges (qpos[24..31]). Its mass
         comes from the geom: 567 kg/m³ × 0.05³ = 0.070875 kg. Contact priority 1 makes its
         friction the contact's (not the larger of the pair), so the robot layer's friction
         randomisation acts on every cube contact; nominally both sides are 1, so nothing changes. -->
    <body name="object" pos="1 0.87 0.2">
      <joint name="object:joint" type="free" damping="0.01"/>
      <geom name="object" type="box" size="0.025 0.025 0.025" density="567" condim="4" priority="1" rgba="0.9 0.55 0.15 1"/>
      <site name="object:center" type="sphere" size="0.01" rgba="1 0 0 0"/>
    </body>

    <!-- Goal marker: a mocap body the task moves; its geom never collides. -->
    <body name="target" pos="1 0.87 0.2" mocap="true">
      <geom name="target" type="box" size="0.025 0.025 0.025" condim="4" contype="0" conaffinity="0" group="2"
            rgba="0.2 0.8 0.3 0.4"/>
      <site name="target:center" type="sphere" size="0.01" rgba="1 0 0 0"/>
    </body>
  </worldbody>

  <!-- Hand self-collision only through these pairs, frictionless (condim 1), as GR's shared.xml
       lists them: C_lfdistal–C_rfdistal appears twice there and is kept twice (npair 19). -->
  <contact>
    <pair geom1="robot0:C_ffdistal" geom2="robot0:C_thdistal" condim="1"/>
    <pair geom1="robot0:C_ffmiddle" geom2="robot0:C_thdistal" condim="1"/>
    <pair geom1="robot0:C_ffproximal" geom2="robot0:C_thdistal" condim="1"/>
    <pair geom1="robot0:C_mfproximal" geom2="robot0:C_thdistal" condim="1"/>
    <pair geom1="robot0:C_mfdistal" geom2="robot0:C_thdistal" condim="1"/>
    <pair geom1="robot0:C_rfdistal" geom2="robot0:C_thdistal" condim="1"/>
    <pair geom1="robot0:C_lfdistal" geom2="robot0:C_thdistal" condim="1"/>
    <pair geom1="robot0:C_palm0" geom2="robot0:C_thdistal" condim="1"/>
    <pair geom1="robot0:C_mfdistal" geom2="robot0:C_ffdistal" condim="1"/>
    <pair geom1="robot0:C_rfdistal" geom2="robot0:C_mfdistal" condim="1"/>
    <pair geom1="robot0:C_lfdistal" geom2="robot0:C_rfdistal" condim="1"/>
    <pair geom1="robot0:C_mfproximal" geom2="robot0:C_ffproximal" condim="1"/>
    <pair geom1="robot0:C_rfproximal" geom2="robot0:C_mfproximal" condim="1"/>
    <pair geom1="robot0:C_lfproximal" geom2="robot0:C_rfproximal" condim="1"/>
    <pair geom1="robot0:C_lfdistal" geom2="robot0:C_rfdistal" condim="1"/>
    <pair geom1="robot0:C_lfdistal" geom2="robot0:C_mfdistal" condim="1"/>
    <pair geom1="robot0:C_lfdistal" geom2="robot0:C_rfmiddle" condim="1"/>
    <pair geom1="robot0:C_lfmiddle" geom2="robot0:C_rfdistal" condim="1"/>
    <pair geom1="robot0:C_lfmiddle" geom2="robot0:C_rfmiddle" condim="1"/>
  </contact>

  <!-- The two-joint finger tendons (§3.6). *J1c (range ±1 mm) is the J0↔J1 coupling that moves the
       unactuated distal joints; *J1u / *J1d cannot reach their limits inside the joint box but are
       kept as in GR. -->
  <tendon>
    <fixed name="robot0:T_FFJ1c" range="-0.001 0.001">
      <joint joint="robot0:FFJ0" coef="0.00705"/>
      <joint joint="robot0:FFJ1" coef="-0.00805"/>
    </fixed>
    <fixed name="robot0:T_FFJ1u" range="-0.007 0.03">
      <joint joint="robot0:FFJ0" coef="0.00705"/>
      <joint joint="robot0:FFJ1" coef="0.00805"/>
    </fixed>
    <fixed name="robot0:T_FFJ1d" range="-0.03 0.007">
      <joint joint="robot0:FFJ0" coef="-0.00705"/>
      <joint joint="robot0:FFJ1" coef="-0.00805"/>
    </fixed>
    <fixed name="robot0:T_MFJ1c" range="-0.001 0.001">
      <joint joint="robot0:MFJ0" coef="0.00705"/>
      <joint joint="robot0:MFJ1" coef="-0.00805"/>
    </fixed>
    <fixed name="robot0:T_MFJ1u" range="-0.007 0.03">
      <joint joint="robot0:MFJ0" coef="0.00705"/>
      <joint joint="robot0:MFJ1" coef="0.00805"/>
    </fixed>
    <fixed name="robot0:T_MFJ1d" range="-0.03 0.007">
      <joint joint="robot0:MFJ0" coef="-0.00705"/>
      <joint joint="robot0:MFJ1" coef="-0.00805"/>
    </fixed>
    <fixed name="robot0:T_RFJ1c" range="-0.001 0.001">
      <joint joint="robot0:RFJ0" coef="0.00705"/>
      <joint joint="robot0:RFJ1" coef="-0.00805"/>
    </fixed>
    <fixed name="robot0:T_RFJ1u" range="-0.007 0.03">
      <joint joint="robot0:RFJ0" coef="0.00705"/>
      <joint joint="robot0:RFJ1" coef="0.00805"/>
    </fixed>
    <fixed name="robot0:T_RFJ1d" range="-0.03 0.007">
      <joint joint="robot0:RFJ0" coef="-0.00705"/>
      <joint joint="robot0:RFJ1" coef="-0.00805"/>
    </fixed>
    <fixed name="robot0:T_LFJ1c" range="-0.001 0.001">
      <joint joint="robot0:LFJ0" coef="0.00705"/>
      <joint joint="robot0:LFJ1" coef="-0.00805"/>
    </fixed>
    <fixed name="robot0:T_LFJ1u" range="-0.007 0.03">
      <joint joint="robot0:LFJ0" coef="0.00705"/>
      <joint joint="robot0:LFJ1" coef="0.00805"/>
    </fixed>
    <fixed name="robot0:T_LFJ1d" range="-0.03 0.007">
      <joint joint="robot0:LFJ0" coef="-0.00705"/>
      <joint joint="robot0:LFJ1" coef="-0.00805"/>
    </fixed>
  </tendon>

  <!-- 20 position servos, force = kp·(ctrl − q), ctrlrange = the joint's range; order = action index.
       The distal J0 joints have none (they follow J1 through *J1c). -->
  <actuator>
    <position name="robot0:A_WRJ1" class="robot0:asset_class" joint="robot0:WRJ1" kp="5" ctrlrange="-0.489 0.14" forcerange="-4.785 4.785"/>
    <position name="robot0:A_WRJ0" class="robot0:asset_class" joint="robot0:WRJ0" kp="5" ctrlrange="-0.698 0.489" forcerange="-2.175 2.175"/>
    <position name="robot0:A_FFJ3" class="robot0:asset_class" joint="robot0:FFJ3" kp="1" ctrlrange="-0.349 0.349" forcerange="-0.9 0.9"/>
    <position name="robot0:A_FFJ2" class="robot0:asset_class" joint="robot0:FFJ2" kp="1" ctrlrange="0 1.571" forcerange="-0.9 0.9"/>
    <position name="robot0:A_FFJ1" class="robot0:asset_class" joint="robot0:FFJ1" kp="1" ctrlrange="0 1.571" forcerange="-0.7245 0.7245"/>
    <position name="robot0:A_MFJ3" class="robot0:asset_class" joint="robot0:MFJ3" kp="1" ctrlrange="-0.349 0.349" forcerange="-0.9 0.9"/>
    <position name="robot0:A_MFJ2" class="robot0:asset_class" joint="robot0:MFJ2" kp="1" ctrlrange="0 1.571" forcerange="-0.9 0.9"/>
    <position name="robot0:A_MFJ1" class="robot0:asset_class" joint="robot0:MFJ1" kp="1" ctrlrange="0 1.571" forcerange="-0.7245 0.7245"/>
    <position name="robot0:A_RFJ3" class="robot0:asset_class" joint="robot0:RFJ3" kp="1" ctrlrange="-0.349 0.349" forcerange="-0.9 0.9"/>
    <position name="robot0:A_RFJ2" class="robot0:asset_class" joint="robot0:RFJ2" kp="1" ctrlrange="0 1.571" forcerange="-0.9 0.9"/>
    <position name="robot0:A_RFJ1" class="robot0:asset_class" joint="robot0:RFJ1" kp="1" ctrlrange="0 1.571" forcerange="-0.7245 0.7245"/>
    <position name="robot0:A_LFJ4" class="robot0:asset_class" joint="robot0:LFJ4" kp="1" ctrlrange="0 0.785" forcerange="-0.9 0.9"/>
    <position name="robot0:A_LFJ3" class="robot0:asset_class" joint="robot0:LFJ3" kp="1" ctrlrange="-0.349 0.349" forcerange="-0.9 0.9"/>
    <position name="robot0:A_LFJ2" class="robot0:asset_class" joint="robot0:LFJ2" kp="1" ctrlrange="0 1.571" forcerange="-0.9 0.9"/>
    <position name="robot0:A_LFJ1" class="robot0:asset_class" joint="robot0:LFJ1" kp="1" ctrlrange="0 1.571" forcerange="-0.7245 0.7245"/>
    <position name="robot0:A_THJ4" class="robot0:asset_class" joint="robot0:THJ4" kp="1" ctrlrange="-1.047 1.047" forcerange="-2.3722 2.3722"/>
    <position name="robot0:A_THJ3" class="robot0:asset_class" joint="robot0:THJ3" kp="1" ctrlrange="0 1.222" forcerange="-1.45 1.45"/>
    <position name="robot0:A_THJ2" class="robot0:asset_class" joint="robot0:THJ2" kp="1" ctrlrange="-0.209 0.209" forcerange="-0.99 0.99"/>
    <position name="robot0:A_THJ1" class="robot0:asset_class" joint="robot0:THJ1" kp="1" ctrlrange="-0.524 0.524" forcerange="-0.99 0.99"/>
    <position name="robot0:A_THJ0" class="robot0:asset_class" joint="robot0:THJ0" kp="1" ctrlrange="-1.571 0" forcerange="-0.81 0.81"/>
  </actuator>

  <!-- Fingertip force/torque first (5 × 6 values, what the task reads as IsaacGym's fingertip
       force sensors: the reaction between the distal link and its parent, in the site frame),
       then GR's 5 touch sensors. -->
  <sensor>
    <force name="robot0:ff_force" site="robot0:S_fftip"/>
    <torque name="robot0:ff_torque" site="robot0:S_fftip"/>
    <force name="robot0:mf_force" site="robot0:S_mftip"/>
    <torque name="robot0:mf_torque" site="robot0:S_mftip"/>
    <force name="robot0:rf_force" site="robot0:S_rftip"/>
    <torque name="robot0:rf_torque" site="robot0:S_rftip"/>
    <force name="robot0:lf_force" site="robot0:S_lftip"/>
    <torque name="robot0:lf_torque" site="robot0:S_lftip"/>
    <force name="robot0:th_force" site="robot0:S_thtip"/>
    <torque name="robot0:th_torque" site="robot0:S_thtip"/>
    <touch name="robot0:ST_Tch_fftip" site="robot0:Tch_fftip"/>
    <touch name="robot0:ST_Tch_mftip" site="robot0:Tch_mftip"/>
    <touch name="robot0:ST_Tch_rftip" site="robot0:Tch_rftip"/>
    <touch name="robot0:ST_Tch_lftip" site="robot0:Tch_lftip"/>
    <touch name="robot0:ST_Tch_thtip" site="robot0:Tch_thtip"/>
  </sensor>
</mujoco>
