<!--
  Two-state parallel-jaw gripper with soft pads (paper, section 3.4: "only two configurations:
  open and closed. The force exerted by the fingers is fixed, and the fingers can be covered with
  various pads to increase friction and compliance").

  Standalone model: it is attached to the SCARA wrist by assets/scara.xml
  (<attach model="gripper" body="palm" prefix="gripper_"/>), so every name below appears in the
  compiled cell with the prefix "gripper_" (gripper_pad_left, gripper_grip, gripper_tcp, ...).

  Frame: origin at the wrist flange, z up, x = the closing axis (the grasping line), so the wrist
  angle theta is the direction of the grasping line in the horizontal plane.
  Derivation of each constant: assets/README.md.
-->
<mujoco model="gripper">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="gripper">
      <default class="finger_slide">
        <!-- armature 0.05 kg: the jaw drive's reflected inertia; it also keeps the 40 g fingers
             from overshooting their (soft) limits. damping 25 N s/m: closing speed at the 10 N
             force limit is F/d = 0.4 m/s, i.e. ~0.11 s for the full 44 mm stroke. The damping
             acts only while the fingers move, so the static squeeze stays exactly F. -->
        <joint type="slide" range="0 0.044" armature="0.05" damping="25" solreflimit="0.004 1"/>
      </default>
      <default class="collision">
        <!-- collision geoms: contype 2 / conaffinity 1: gripper geoms touch the table and
             objects (contype 1, conaffinity 3) but never each other, so a closed empty gripper
             makes no contacts. The gripper's boxes are also what is drawn (group 2, the orange
             the side camera's grading recognises), so it has no separate visual geoms. -->
        <geom contype="2" conaffinity="1" rgba="0.95 0.40 0.05 1" group="2"/>
        <default class="finger">
          <!-- finger plate: 10 mm thick (x), 24 mm wide (y), 92 mm long (z). -->
          <geom type="box" size="0.005 0.012 0.046" mass="0.04"/>
        </default>
        <default class="pad">
          <!-- Soft pad, 4 x 24 x 24 mm. priority 1: the pad's condim/friction/solref/solimp rule
               every pad-object contact, whatever the object's own class says.
               condim 4: sliding + torsional friction (the paper's soft-finger resistance to
               rotation about the grasping line).
               friction: slide 1.0 (rubber on plastic/wood); torsion 0.007 m = (2/3)*mu*a for a
               contact patch of radius a ~ 10 mm: a 4 mm pad pressed at 10 N on the cell's curved,
               tapered objects touches over part of its 24 mm face, not all of it (the value was
               chosen by measurement: assets/README.md, "Pad torsion").
               solref 0.004 = 2 * timestep, the stiffest MuJoCo accepts: the least soft-friction
               creep of a held object (measured: assets/README.md, "Soft friction").
               solimp 0.95 0.99 0.001: the pad compresses ~0.1 mm at 10 N. -->
          <geom type="box" size="0.002 0.012 0.012" mass="0.002" priority="1" condim="4"
                friction="1.0 0.007 0.0001" solref="0.004 1" solimp="0.95 0.99 0.001"
                rgba="0.80 0.25 0.02 1"/>
        </default>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- gravcomp 1: the arm's servos carry the gripper's own weight (as the Adept's integral
         action does), so only a held object loads the quill servo. -->
    <body name="palm" childclass="gripper" gravcomp="1">
      <geom name="palm" class="collision" type="box" size="0.075 0.02 0.015" pos="0 0 -0.015" mass="0.2"/>
      <!-- tool centre point: midway between the pad centres, 110 mm below the flange. -->
      <site name="tcp" pos="0 0 -0.11" size="0.004" group="5" rgba="0 1 0 0"/>
      <!-- open: pad inner faces at x = +-0.045, i.e. a 90 mm opening; the 44 mm stroke of each
           finger leaves a 2 mm gap when closed empty. -->
      <body name="finger_left" pos="0 0 -0.03" gravcomp="1">
        <joint name="slide_left" class="finger_slide" axis="-1 0 0"/>
        <geom name="finger_left" class="finger" pos="0.054 0 -0.046"/>
        <geom name="pad_left" class="pad" pos="0.047 0 -0.08"/>
      </body>
      <body name="finger_right" pos="0 0 -0.03" gravcomp="1">
        <joint name="slide_right" class="finger_slide" axis="1 0 0"/>
        <geom name="finger_right" class="finger" pos="-0.054 0 -0.046"/>
        <geom name="pad_right" class="pad" pos="-0.047 0 -0.08"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- span = total closing travel of both fingers [m]; with coefficient 1 each finger gets the
         full actuator force. -->
    <fixed name="span">
      <joint joint="slide_left" coef="1"/>
      <joint joint="slide_right" coef="1"/>
    </fixed>
  </tendon>

  <equality>
    <!-- a parallel jaw: both fingers move together (rack and pinion), centring the object. -->
    <joint name="symmetric" joint1="slide_left" joint2="slide_right" polycoef="0 1 0 0 0"
           solref="0.004 1"/>
  </equality>

  <actuator>
    <!-- The grip: a position servo on the span aimed past closure and saturated at its force
         range. ctrl 0 = open (span 0); ctrl 0.12 = close: at the largest possible span (0.088)
         the error is still 0.032 m * kp 2000 = 64 N > 10 N, so the force is exactly
         forcerange = 10 N per pad whatever the object's width. -->
    <position name="grip" tendon="span" kp="2000" ctrlrange="0 0.12" forcerange="-10 10"/>
  </actuator>
</mujoco>
