<!--
  The grasp_cell workcell (paper, section 3 and figure 7): a black work surface, an
  AdeptOne-like SCARA arm with a two-state parallel-jaw gripper, a stationary top-view camera
  over the work area, a side camera looking at a fixed presentation pose in front of a black
  backdrop, and an overview camera for videos.

  Robot coordinates = world coordinates [m]; z = 0 is the table top; the robot's base axis is
  at the origin and the work area is centred 0.55 m in front of it (+x).
  Objects are added by grasp_cell.workcell (a body with a free joint, class "object").
  Open it on its own: python -m mujoco.viewer -mjcf scenes/workcell.xml
  Derivation of each constant: assets/README.md.
-->
<mujoco model="workcell">
  <compiler angle="radian" autolimits="true"/>

  <!-- 2 ms: a large step for speed; the pads' solref 0.004 is the stiffest it allows (2 dt).
       implicitfast + elliptic cone + impratio 10: the bundled "Model tuning" recipe for
       grasping (elliptic friction cones with impratio 10 stop a held object's creep). -->
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <visual>
    <!-- off-screen buffer big enough for the 768 x 576 top camera (default is 640 x 480). -->
    <global offwidth="768" offheight="576"/>
    <!-- no shadows and no multisampling: ~16 ms per 768 x 576 frame on the CPU, deterministic. -->
    <quality shadowsize="1024" offsamples="0"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
  </visual>

  <asset>
    <material name="black" rgba="0.03 0.03 0.03 1" specular="0" shininess="0" reflectance="0"/>
  </asset>

  <default>
    <default class="object">
      <!-- objects: contype 1 / conaffinity 3 meet the table and the gripper. The pads'
           priority overrides these values in pad contacts; these rule object-table contacts:
           mu 0.6 (plastic/wood on a painted board), soft enough to rest without chatter. -->
      <geom type="mesh" contype="1" conaffinity="3" condim="3" friction="0.6 0.005 0.0001"
            solref="0.01 1" solimp="0.9 0.95 0.001" group="1"/>
    </default>
  </default>

  <custom>
    <!-- fixed grasping height of the tool centre point (pad centres) [m]: the 24 mm pads then
         clear the table by 4 mm and grip objects from ~20 mm tall up (paper: "a fixed grasping
         height"). -->
    <numeric name="grasp_height" data="0.016"/>
    <!-- approach height [m]: the open fingers' tips (12 mm below the tool point) at 0.158 m
         clear every object of the cell with >= 65 mm to spare: objects are at most 90 mm tall
         (ObjectsConfig.max_height_m; the tallest, the dinosaur, is 88 mm: docs/objects.md). -->
    <numeric name="approach_height" data="0.17"/>
  </custom>

  <worldbody>
    <light name="key" directional="true" pos="0.55 0 2" dir="0 0 -1" diffuse="0.6 0.6 0.6"
           specular="0 0 0" castshadow="false"/>
    <!-- the work surface: black (paper, figure 7), top face at z = 0. -->
    <geom name="table" type="box" size="0.6 0.9 0.025" pos="0.3 0 -0.025" material="black"
          contype="1" conaffinity="3" friction="0.6 0.005 0.0001"/>
    <!-- the work area: the top camera's view at table level (768 x 576 px at 0.60 mm/px),
         site size = half extents (x along the image rows, y along the columns). -->
    <site name="work_area" type="box" pos="0.55 0 0" size="0.1729 0.2306 0.0005" group="5"
          rgba="0 1 0 0"/>
    <!-- presentation pose: the tool centre point in front of the side camera; its yaw (0) puts
         the grasping line along the camera's view axis, so an object turning about the
         grasping line turns in the image plane. -->
    <site name="present" pos="0 0.6 0.14" size="0.005" group="5" rgba="1 0 0 0"/>
    <!-- black backdrop behind the presentation pose, seen only by the side camera. -->
    <geom name="backdrop" type="box" size="0.01 0.3 0.3" pos="0.4 0.6 0.3" material="black"
          contype="0" conaffinity="0"/>

    <!-- top camera: straight down from 0.78 m over the work-area centre, fovy 25 deg:
         576 px span 2 * 0.78 * tan(12.5 deg) = 0.346 m (0.60 mm/px), so that the longest
         objects (227 mm) stay inside the view at any yaw with the placement jitter; the
         height also keeps the parallax of tall objects small. Image right = -y,
         image up = +x (away from the robot). -->
    <camera name="top" pos="0.55 0 0.78" xyaxes="0 -1 0 1 0 0" fovy="25" resolution="768 576"/>
    <!-- camera resolutions are the image sizes grasp_cell renders (cam_resolution). -->
    <!-- side camera: horizontal, 0.45 m before the presentation pose, looking along +x, at the
         height where a held object's lowest point sits when it has not moved (present z 0.14
         less grasp height 0.016 = 0.124 m): the unknown depth of the lowest point along the
         view axis then barely shifts its image row (measured: worst height error 1.67 -> 1.03
         mm over 56 held poses). -->
    <camera name="side" pos="-0.45 0.6 0.124" xyaxes="0 -1 0 0 0 1" fovy="40" resolution="640 480"/>
    <camera name="overview" pos="1.5 -1.1 1.0" xyaxes="0.707 0.707 0 -0.35 0.35 0.87" fovy="45"
            resolution="640 480"/>
  </worldbody>

  <!-- the arm (and, attached to its wrist, the gripper), merged in as written. -->
  <include file="../assets/scara.xml"/>

  <keyframe>
    <!-- home: shoulder -120 deg, elbow +120 deg, quill up, wrist 0, gripper open. The tool point
         is then at (0.1625, -0.368, 0.21) and the whole arm is behind the top camera's view
         (which starts at x = 0.406 at every height). Objects added by grasp_cell.workcell get
         their resting pose appended to this keyframe. -->
    <key name="home" qpos="-2.0944 2.0944 0 0 0 0" ctrl="-2.0944 2.0944 0 0 0"/>
  </keyframe>
</mujoco>
