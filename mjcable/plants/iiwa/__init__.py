"""The parts of the `mujoco-iiwa` plant (:mod:`mjcable.plants.mujoco_iiwa`), one concept each.

- :mod:`~mjcable.plants.iiwa.scene`: the scene files, the arms' names and frames, the MJCF
  rewriting that loads them.
- :mod:`~mjcable.plants.iiwa.proxies`: the capsules covering the arms for collision avoidance.
- :mod:`~mjcable.plants.iiwa.seed`: the analytic (planar) inverse kinematics that starts the IK.
- :mod:`~mjcable.plants.iiwa.ik`: mink differential IK of both arms.
- :mod:`~mjcable.plants.iiwa.distance`: the distance between the two arms.
- :mod:`~mjcable.plants.iiwa.options`: the plant's keyword options and their checks.
- :mod:`~mjcable.plants.iiwa.physics`: the physics model (table, contacts, the cable chain).
- :mod:`~mjcable.plants.iiwa.demo`: the viewer demo, ``models/demo.xml``.
"""
