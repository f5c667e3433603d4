<!--
  mjcable's work cell: two KUKA iiwa 14 arms hanging from an overhead gantry above a table,
  holding a planar cable by its ends. See models/README.md.

  To look at it: `mjcable view` (this cell with its demo cable, keyframe "hold") or
  `mjcable view TASK` (the plant's scene for a task); `mjcable export-scene TASK` writes a
  self-contained copy that MuJoCo loads from any folder.

  The arms are the MuJoCo Menagerie `kuka_iiwa_14/iiwa14.xml` (third-party data, never copied
  into the package). Its path below is relative to a Menagerie root, which MJCF cannot find by
  itself: the Python plant (mjcable/plants/mujoco_iiwa.py) builds its scenes from this file and
  replaces it with mjcable.menagerie.iiwa14_xml() ($MJCABLE_MENAGERIE, else robot_descriptions),
  drops the demo include (demo.xml: default cable, floating grippers, keyframe), attaches
  models/gripper.xml rigidly to each flange and adds the task's cable.

  Task coordinates: world x, y in metres; the task plane is z = pos of site `task_plane`.
-->
<mujoco model="mjcable_two_iiwa">
  <compiler angle="radian" autolimits="true"/>
  <!-- Gravity off in the viewer: MJCF cannot give the attached arms gravity compensation, and
       the position servos alone would let them sag. The plant turns gravity on and sets
       gravcomp on the arms, the grippers and (floating) the cable. -->
  <option timestep="0.002" integrator="implicitfast" gravity="0 0 0"/>

  <statistic center="0.35 0 1.15" extent="1.4" meansize="0.05"/>

  <visual>
    <global azimuth="-90" elevation="-25" offwidth="1920" offheight="1080"/>
    <headlight diffuse="0.55 0.55 0.55" ambient="0.25 0.25 0.25" specular="0.1 0.1 0.1"/>
    <quality shadowsize="4096"/>
    <map znear="0.01"/>
  </visual>

  <asset>
    <!-- Relative to a Menagerie root: resolved by mjcable (mjcable.menagerie), see above. -->
    <model name="iiwa14" file="kuka_iiwa_14/iiwa14.xml"/>
    <!-- Used by demo.xml (the viewer's floating grippers); the plant attaches its own copy. -->
    <model name="gripper" file="gripper.xml"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.92 0.94 0.97" rgb2="0.55 0.6 0.68"
      width="512" height="3072"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.82 0.83 0.85" rgb2="0.72 0.73 0.75"
      width="512" height="512"/>
    <material name="floor" texture="floor" texrepeat="6 6"/>
    <material name="table_top" rgba="0.93 0.92 0.88 1" specular="0.1"/>
    <material name="table_leg" rgba="0.35 0.36 0.38 1"/>
    <material name="gantry" rgba="0.3 0.33 0.38 1" specular="0.3"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.35 -1.2 3.0" dir="0 0.4 -1" directional="true" castshadow="true"
      diffuse="0.6 0.6 0.6"/>
    <light name="fill" pos="0.35 1.5 2.5" dir="0 -0.5 -1" directional="true" castshadow="false"
      diffuse="0.25 0.25 0.25"/>
    <geom name="floor" type="plane" size="3 3 0.05" material="floor" contype="0" conaffinity="0"/>

    <!-- The task plane: task (x, y) = world (x, y) at this height. -->
    <site name="task_plane" pos="0 0 0.76" size="0.005" group="4" rgba="0 0 1 1"/>

    <!-- Table: its top is 2 mm (the default cable's radius) below the task plane; the plant
         moves it to plane - cable radius. Only the top collides, with collision bit 2, which
         only the plant's cable (on_table mode) has: the arms' spheres (bit 1) pass through. -->
    <body name="table" pos="0.35 0 0">
      <geom name="table" type="box" size="0.55 0.5 0.02" pos="0 0 0.738" material="table_top"
        contype="0" conaffinity="2" friction="0.3 0.005 0.0001"/>
      <geom name="leg1" type="cylinder" size="0.025 0.359" pos="0.5 0.45 0.359"
        material="table_leg" contype="0" conaffinity="0"/>
      <geom name="leg2" type="cylinder" size="0.025 0.359" pos="-0.5 0.45 0.359"
        material="table_leg" contype="0" conaffinity="0"/>
      <geom name="leg3" type="cylinder" size="0.025 0.359" pos="0.5 -0.45 0.359"
        material="table_leg" contype="0" conaffinity="0"/>
      <geom name="leg4" type="cylinder" size="0.025 0.359" pos="-0.5 -0.45 0.359"
        material="table_leg" contype="0" conaffinity="0"/>
    </body>

    <!-- Overhead gantry (visual only): a beam along x whose underside carries both arm bases. -->
    <body name="gantry" pos="0.35 0 0">
      <geom name="beam" type="box" size="0.95 0.09 0.05" pos="0 0 1.856" material="gantry"
        contype="0" conaffinity="0"/>
      <geom name="post1" type="box" size="0.06 0.06 0.953" pos="0.95 0 0.953" material="gantry"
        contype="0" conaffinity="0"/>
      <geom name="post2" type="box" size="0.06 0.06 0.953" pos="-0.95 0 0.953" material="gantry"
        contype="0" conaffinity="0"/>
    </body>

    <!-- Arm bases, upside down under the beam (base z axis pointing down), 0.3 m apart along x.
         Arm 1 holds cable end 1 (on the left in the tasks), its base x axis pointing to world
         azimuth 150 deg; arm 2 holds end 2, base x at -30 deg. The half turn between them keeps
         each arm's joint-1 zero towards its own side and the bases' cable connectors apart. -->
    <body name="arm1_mount" pos="0.2 0 1.806" quat="0 0.258819 0.965926 0">
      <attach model="iiwa14" body="base" prefix="arm1/"/>
    </body>
    <body name="arm2_mount" pos="0.5 0 1.806" quat="0 0.965926 -0.258819 0">
      <attach model="iiwa14" body="base" prefix="arm2/"/>
    </body>

    <!-- "front" (the plant's default for video): the task area from the front, above it. -->
    <camera name="front" pos="0.35 -0.95 1.4" xyaxes="1 0 0 0 0.52 0.854" fovy="45"/>
    <camera name="side" pos="-0.9 -0.9 1.6" xyaxes="0.707 -0.707 0 0.35 0.35 0.87" fovy="50"/>
  </worldbody>

  <include file="demo.xml"/>
</mujoco>
