"""Simulated human demonstrations of the paper's two tasks, and a world that executes trees.

The paper's datasets (trash disposal, 19 participants x 3 demonstrations, 67 features; stacking three
cubes, 10 participants x 6 demonstrations, 97 features) are not public. This sub-package makes data
that behaves like them and a world to run the learned trees in:

- :mod:`~bt_learner_ros.simulation.tasks`: the task definitions -- tracked objects and which of their
  pair features are kept, scene layouts, the demonstrated actions and the robot skill behind each, the
  manually defined necessary conditions (for N_cs), the pre-defined baseline features, the goal test;
  plus the shared kinematics (minimum-jerk reaching, objects falling onto what lies below);
- :mod:`~bt_learner_ros.simulation.demonstrations`: the human demonstration generator (participant
  style and speed, start poses, marker noise, occlusion dropouts, jittered label boundaries);
- :mod:`~bt_learner_ros.simulation.world`: the world simulator, a :class:`~bt_learner_ros.bt.behaviours.SkillRunner`
  and feature source (scene, physics, the robot's skills, perturbations);
- :mod:`~bt_learner_ros.simulation.sensing`: how the world's markers are sensed (marker noise, brief
  occlusions, the occlusion hold, and a hook for what perception does beyond it);
- :mod:`~bt_learner_ros.simulation.harness`: the execution harness, a tree ticked against the world in
  simulated time in either engine (:func:`~bt_learner_ros.simulation.harness.run_simulated`);
- :mod:`~bt_learner_ros.simulation.scenes`: the new-scene execution protocol of the evaluation.

Everything is in metres and seconds, in the table frame (origin at the table marker on the table
surface, x to the right, y away from the demonstrator, z up). Nothing here imports rclpy.
"""
