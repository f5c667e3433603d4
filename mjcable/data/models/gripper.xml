<!--
  mjcable's cable gripper: a simple rigid two-finger clamp for the KUKA iiwa 14 flange.
  Our own model (no third-party data). The body frame is the arm's flange frame (the Menagerie
  iiwa14 `attachment_site`): z along the tool axis, out of the flange. The site `tcp` is where
  the cable end is clamped, 0.10 m out along z, with x along the cable and z along the tool axis
  (pointing down into the task plane when the arm holds the cable).
  No childclass on the body: elements added under it (the cable chain) keep the defaults.
  Nothing here collides: the visual geoms (group 2) never, the spheres of class
  `gripper_collision` (group 3) only in the plant's IK model, where its collision avoidance
  between the two arms uses them.
-->
<mujoco model="mjcable_gripper">
  <compiler angle="radian"/>

  <default>
    <default class="gripper">
      <geom type="box" contype="0" conaffinity="0" group="2" material="gripper_grey"/>
      <site size="0.004" group="4" rgba="1 0 0 1"/>
      <default class="gripper_collision">
        <geom type="sphere" group="3" contype="0" conaffinity="0" material="gripper_grey"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="gripper_grey" rgba="0.55 0.57 0.6 1" specular="0.4" shininess="0.3"/>
    <material name="gripper_dark" rgba="0.12 0.12 0.13 1" specular="0.2" shininess="0.2"/>
  </asset>

  <worldbody>
    <body name="gripper">
      <inertial pos="0 0 0.035" mass="0.45" diaginertia="0.0006 0.0006 0.0003"/>
      <!-- flange adapter and housing -->
      <geom name="adapter" class="gripper" type="cylinder" size="0.038 0.008" pos="0 0 0.008"/>
      <geom name="housing" class="gripper" size="0.028 0.034 0.022" pos="0 0 0.038"/>
      <!-- two fingers closing along y, clamping the cable that runs along x at the tcp -->
      <geom name="finger_a" class="gripper" size="0.014 0.005 0.021" pos="0 0.0075 0.0805" material="gripper_dark"/>
      <geom name="finger_b" class="gripper" size="0.014 0.005 0.021" pos="0 -0.0075 0.0805" material="gripper_dark"/>
      <geom name="collision_housing" class="gripper_collision" size="0.042" pos="0 0 0.035"/>
      <geom name="collision_fingers" class="gripper_collision" size="0.022" pos="0 0 0.08"/>
      <site name="tcp" class="gripper" pos="0 0 0.1"/>
    </body>
  </worldbody>
</mujoco>
