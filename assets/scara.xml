<!--
  A 4-DOF SCARA arm with AdeptOne proportions (paper, section 3.4): shoulder and elbow hinges
  about vertical axes (inner link 425 mm, outer link 375 mm), a vertical quill (200 mm stroke)
  and a wrist roll theta. The gripper (assets/gripper.xml, declared below as the "gripper" model
  asset) is attached to the wrist flange.

  Compiles on its own; scenes/workcell.xml includes it as written (so its names appear unchanged).
  Coordinates: base axis at the world origin, z = 0 at the table top.
  Derivation of each constant: assets/README.md.
-->
<mujoco model="scara">
  <compiler angle="radian" autolimits="true"/>

  <asset>
    <!-- the gripper, attached to the wrist flange below (names prefixed gripper_). -->
    <model name="gripper" file="gripper.xml"/>
  </asset>

  <default>
    <default class="scara">
      <default class="visual">
        <!-- visual geoms: the arm's links are drawn but never collide: the paper's cell has
             nothing within reach of the links, and only the gripper (its "collision" class)
             touches the table and the object. -->
        <geom contype="0" conaffinity="0" group="2" rgba="0.22 0.26 0.34 1"/>
      </default>
      <!-- Servo gains: each joint is a position servo with natural frequency ~40 rad/s (6.4 Hz)
           and damping ratio ~1.1 at its nominal inertia I (armature + links + a 0.5 kg object):
           kp = I w^2, kv = 2 zeta sqrt(kp I). The armature (reflected motor inertia) dominates
           I, so the ratio stays near critical over the whole workspace: no overshoot.
           With timestep 2 ms, w dt = 0.08, far inside explicit stability; kv is integrated
           implicitly (implicitfast). -->
      <default class="shoulder">
        <!-- +-150 deg (AdeptOne joint 1). I = 3.0 armature + 1.3..2.0 arm: ~5 kg m^2. -->
        <joint type="hinge" axis="0 0 1" range="-2.618 2.618" armature="3.0" damping="0"/>
        <position kp="8000" kv="440" ctrlrange="-2.618 2.618"/>
      </default>
      <default class="elbow">
        <!-- +-147 deg (AdeptOne joint 2). I = 1.0 armature + ~0.35: ~1.35 kg m^2. -->
        <joint type="hinge" axis="0 0 1" range="-2.566 2.566" armature="1.0" damping="0"/>
        <position kp="2200" kv="120" ctrlrange="-2.566 2.566"/>
      </default>
      <default class="quill">
        <!-- 200 mm stroke, positive = down. m = 4 armature + 1.4 arm (+ object): ~5.6 kg.
             The arm's own weight is compensated (gravcomp), a held 0.5 kg object sags the
             servo by m g / kp = 0.5 * 9.81 / 9000 = 0.55 mm, inside the 1 mm tolerance. -->
        <joint type="slide" axis="0 0 -1" range="0 0.2" armature="4.0" damping="0"/>
        <position kp="9000" kv="500" ctrlrange="0 0.2"/>
      </default>
      <default class="wrist">
        <!-- +-277 deg (AdeptOne joint 4). I = 0.05 armature + gripper and object ~0.003. -->
        <joint type="hinge" axis="0 0 1" range="-4.835 4.835" armature="0.05" damping="0"/>
        <position kp="85" kv="4.6" ctrlrange="-4.835 4.835"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="scara">
      <geom name="column" class="visual" type="cylinder" size="0.09 0.2" pos="0 0 0.2" mass="20"/>
      <!-- shoulder axis on the base axis; the inner link 425 mm long, 400 mm above the table. -->
      <body name="inner_link" pos="0 0 0.42">
        <joint name="shoulder" class="shoulder"/>
        <geom name="inner_link" class="visual" type="box" size="0.2575 0.05 0.025" pos="0.2125 0 0" mass="4"/>
        <body name="outer_link" pos="0.425 0 0.05">
          <joint name="elbow" class="elbow"/>
          <geom name="outer_link" class="visual" type="box" size="0.2275 0.04 0.025" pos="0.1875 0 0" mass="2.5"/>
          <!-- the quill at the outer link's end, 375 mm from the elbow. At quill 0 (fully up)
               the flange is at z = 0.32 and the tool centre point at z = 0.21. -->
          <body name="quill" pos="0.375 0 0" gravcomp="1">
            <joint name="quill" class="quill"/>
            <geom name="quill" class="visual" type="cylinder" size="0.015 0.15" pos="0 0 0" mass="0.8"/>
            <body name="wrist" pos="0 0 -0.15" gravcomp="1">
              <joint name="wrist" class="wrist"/>
              <geom name="flange" class="visual" type="cylinder" size="0.03 0.005" pos="0 0 -0.005" mass="0.3"/>
              <site name="flange" pos="0 0 0" size="0.005" group="5" rgba="0 0 1 0"/>
              <attach model="gripper" body="palm" prefix="gripper_"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="shoulder" joint="shoulder" class="shoulder"/>
    <position name="elbow" joint="elbow" class="elbow"/>
    <position name="quill" joint="quill" class="quill"/>
    <position name="wrist" joint="wrist" class="wrist"/>
  </actuator>
</mujoco>
