<!--
  LunarLanderContinuous (Gymnasium box2d/lunar_lander.py, v3) as a planar MuJoCo model, written
  for this workbench from docs/tasks.md §1.4 (issue #11). Box2D x is our x, Box2D y
  is our z, y points out of the plane; lengths are Box2D pixels / SCALE 30.

  * hull: the LANDER_POLY hexagon extruded 1 m deep (y = ±0.5), density 5 per m³, so its mass
    and inertia are Box2D's per-area ones: 4.8167 kg, centroid z 0.1013 m above the origin,
    I_yy 0.7839 kg·m² about it. Slide x, slide z and a hinge about −y, so that a positive angle
    turns counter-clockwise in the x–z view, Box2D's sign.
  * legs: 4 × 16 px boxes (half 2/30 × 8/30 m), density 1 (0.0711 kg each), centred at
    (−i·20/30, −18/30) from the hull origin for i = −1 (right, `leg_right`, Box2D legs[0]) and
    i = +1 (left), hinged at the hull origin. Box2D's limits ([0.4, 0.9] and [−0.9, −0.4] rad)
    are on its joint angle, which counts from the reference angle the joint was made at (each
    leg is created turned i·0.05 rad, so referenceAngle = i·0.05): the legs' own angles are
    [0.35, 0.85] and [−0.85, −0.35] rad, and those are our ranges. With the limits read as
    angles the feet splayed 0.05 rad wider and the lander stood 6 cm lower than on Box2D.
  * Box2D's shapes carry a 1 cm skin each (b2_polygonRadius), and a resting leg's corner stays
    1.76 cm above the terrain edge (measured, results/lunar/scripts/legs_rest.py); the terrain's
    contact margin of 0.0176 m holds it there, and the contact sensors fire within it, as
    Box2D's contacts do when the skins meet.
  * Box2D's leg motor (speed 0.3·i, max torque 40) is a velocity servo with kv·0.3 ≥ 40, so that
    it saturates at the limit like a stiff spring: kv = 1000, forcerange ±40, ctrl fixed at
    0.3·i by the task.
  * friction: MuJoCo takes the larger of a pair, Box2D the geometric mean; terrain 0.1, hull 0.1,
    legs √(0.1·0.2) = 0.1414.
  * terrain: a 2 × 11 height field over x ∈ [0, 20], its columns at x = 0, 2, …, 20, so its
    linear interpolation is Box2D's edge chain; the task writes smooth_y / 6.667 into it.
  * the hull and legs collide only with the terrain (contype 1 / conaffinity 0 against the
    terrain's 0 / 1).
-->
<mujoco model="lunar">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -10" integrator="implicitfast"/>

  <asset>
    <mesh name="hull"
          vertex="-0.466667 -0.5 0.566667  -0.566667 -0.5 0  -0.566667 -0.5 -0.333333
                   0.566667 -0.5 -0.333333  0.566667 -0.5 0  0.466667 -0.5 0.566667
                  -0.466667  0.5 0.566667  -0.566667  0.5 0  -0.566667  0.5 -0.333333
                   0.566667  0.5 -0.333333  0.566667  0.5 0  0.466667  0.5 0.566667"/>
    <hfield name="terrain" nrow="2" ncol="11" size="10 0.6 6.666667 0.5"/>
  </asset>

  <default>
    <geom contype="1" conaffinity="0" condim="3"/>
  </default>

  <worldbody>
    <geom name="terrain" type="hfield" hfield="terrain" pos="10 0 0" contype="0" conaffinity="1" friction="0.1" margin="0.0176"/>
    <body name="hull">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="angle" type="hinge" axis="0 -1 0"/>
      <geom name="hull" type="mesh" mesh="hull" density="5" friction="0.1"/>
      <body name="leg_right">
        <joint name="leg_right" type="hinge" axis="0 -1 0" range="0.35 0.85"/>
        <geom name="leg_right" type="box" size="0.066667 0.5 0.266667" pos="0.666667 0 -0.6" density="1" friction="0.1414"/>
      </body>
      <body name="leg_left">
        <joint name="leg_left" type="hinge" axis="0 -1 0" range="-0.85 -0.35"/>
        <geom name="leg_left" type="box" size="0.066667 0.5 0.266667" pos="-0.666667 0 -0.6" density="1" friction="0.1414"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="leg_right" joint="leg_right" kv="1000" forcerange="-40 40"/>
    <velocity name="leg_left" joint="leg_left" kv="1000" forcerange="-40 40"/>
  </actuator>

  <sensor>
    <contact name="hull_contact" geom1="hull" geom2="terrain" data="found" reduce="mindist" num="1"/>
    <contact name="leg_right_contact" geom1="leg_right" geom2="terrain" data="found" reduce="mindist" num="1"/>
    <contact name="leg_left_contact" geom1="leg_left" geom2="terrain" data="found" reduce="mindist" num="1"/>
  </sensor>

  <!-- The legs start at their limits (Box2D starts them at ±0.05 and lets the solver snap them). -->
  <keyframe>
    <key name="home" qpos="10 13.333333 0 0.35 -0.35"/>
  </keyframe>
</mujoco>
